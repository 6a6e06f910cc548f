# The paper's reward as written: eq. (4)-(5) only, no terminal terms, no time cost.
w: [-0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -1.0, -0.2]
collision: 0.0
goal: 0.0
time_cost: 0.0

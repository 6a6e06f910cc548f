# @package _global_
# The cheap setting for studies of the Q-ANN: `qann sweep -m study=qann variant=base,... hydra.sweep.dir=DIR`,
# then `qann sweep-report DIR --sort q_ann_retrained.success_rate`. Each job trains its variant on three
# training seeds and judges only what an ANN study asks about: the table (q_only), its supervised copy
# (q_ann) and the retrained network (q_ann_retrained), on the VALIDATION worlds, so the test worlds stay
# unseen while variants are chosen (run the chosen one through `dvc repro` for the test worlds). No sensor
# perturbations and no trajectories; the sweep skips the stages nobody reads then: ann_only and train_dqn
# (not in evaluate.methods) and the report (it is about the test worlds).
seeds: [0, 1, 2]
jobs: 2   # seeds in parallel within a stage; with the joblib launcher running the sweep's jobs in parallel
          # too, or on debug budgets (where worker start-up dominates), jobs=1 is faster
evaluate:
  split: validation
  methods: [q_only, q_ann, q_ann_retrained]
  perturbations: []
  trajectory_worlds: 0

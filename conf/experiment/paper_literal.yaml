# @package _global_
# The paper_literal arm (conf/arm/paper_literal.yaml, docs/arms.md) applied to the base config: one chain
# with every choice as printed. `qann params experiment=paper_literal` or a sweep of that one chain;
# `dvc repro` trains it anyway, as the arm `paper_literal`.
defaults:
  - /arm@_global_: paper_literal

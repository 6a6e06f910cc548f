# The documentation site: `mkdocs serve` to read it, `mkdocs build --strict` (run by .ci/run) fails on a
# broken link, a page missing from the nav or an API reference that no longer resolves.
site_name: qann-pipeline
site_description: A reproducible reproduction of "Mobile Robot Path Planning Based on Q-ANN"
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Design: design.md
  - Running it:
      - What dvc repro produces: outputs.md
      - Configuration and DVC: configuration.md
      - Sweeps and launchers: sweeps.md
      - Hostile inputs and concurrent runs: inputs.md
  - The science:
      - The paper's arms: arms.md
      - Verdicts and test families: verdicts.md
      - Learners and evaluation: methods.md
      - Choices beyond the paper: choices.md
      - History of the results: results.md
  - The machinery:
      - Worlds and maps: worlds.md
      - Environment and rollout engine: env.md
  - API reference:
      - Environment and engine: api/envs.md
      - Worlds: api/worlds.md
      - Learners: api/learners.md
      - Evaluation and claims: api/evaluation.md

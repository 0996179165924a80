# The documentation site: `make docs` builds it strictly into site/ (a warning is an error), `make docs-serve` serves it.
# Material for MkDocs renders the pages in docs/; mkdocstrings renders the API reference from the docstrings
# (Markdown with Google-style sections, read statically by griffe). docs/hooks.py adds the generated pages, and renders
# each env card's picture by flying the env (the one part of the build that runs the envs).
site_name: AttitudeGym
site_description: Gymnasium environments for spacecraft attitude control on Basilisk's flight guidance, with SB3 agents measured against classical control.
docs_dir: docs
site_dir: site
strict: true
# the scripts beside the pages make or serve them; they are not pages
exclude_docs: |
  *.py
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

hooks:
  - docs/hooks.py

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_if_no_docstring: false
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true

nav:
  - Home: index.md
  - Install: install.md
  - Tutorials:
      - tutorials/index.md
      - First episode, PD on a torque env: tutorials/first_episode.md
      - Train a residual agent and compare it: tutorials/train_and_compare.md
      - Reaction wheels and env checks in your tests: tutorials/wheels_and_checks.md
      - Train on reaction wheels and compare: tutorials/wheel_agent.md
  - Environments:
      - envs/index.md
      - OrbitAxisSpin-v0: envs/OrbitAxisSpin-v0.md
      - OpNavPoint-v0: envs/OpNavPoint-v0.md
      - OpNavSearch-v0: envs/OpNavSearch-v0.md
      - OrbitAxisSpinWheels-v0: envs/OrbitAxisSpinWheels-v0.md
      - OpNavPointWheels-v0: envs/OpNavPointWheels-v0.md
      - Every env argument: envs/arguments.md
  - Guides:
      - Using an environment: guide/using.md
      - Tasks and physics: guide/tasks-physics.md
      - Reaction wheels: guide/wheels.md
      - Uncertainty options: guide/uncertainty.md
      - Classical baselines: guide/classical-baselines.md
      - Training and evaluating: guide/training.md
      - The run folder and its guarantees: guide/run-folder.md
      - Env validity checks: guide/validity-checks.md
      - Limits and guarantees: guide/limits.md
      - What is reproducible where: guide/reproducibility.md
      - rl-zoo3, SubprocVecEnv, Optuna and other clients: guide/ecosystem.md
      - The RLlib backend: guide/rllib.md
      - The guidance library: guide/guidance.md
      - From the env to Basilisk: guide/basilisk.md
      - Migration: guide/migration.md
      - Contributing: guide/contributing.md
  - Results:
      - results/index.md
      - The committed policies: results/policies.md
      - On reaction wheels: results/wheels.md
      - Learned methods on reaction wheels: results/wheel_methods.md
      - Learned methods (privileged critic, CAPS): results/learned_methods.md
      - The robustness benchmark: results/robustness.md
  - Benchmarks: benchmarks.md
  - API reference:
      - api/index.md
      - guidance: api/guidance.md
      - envs: api/envs.md
      - agents.control: api/agents_control.md
      - agents.runs and evaluation: api/agents_runs.md
      - basilisk: api/basilisk.md
  - Architecture: architecture.md
  - Layout: layout.md
  - Changelog: changelog.md

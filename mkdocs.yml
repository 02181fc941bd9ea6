site_name: etsmc
site_description: Event-triggered sliding-mode trajectory tracking for differential-drive robots
docs_dir: docs
strict: true
# With strict, each of these is an error: a page left out of the navigation, a link to a page or
# an anchor that does not exist.
validation:
  omitted_files: warn
  not_found: warn
  unrecognized_links: warn
  anchors: warn
exclude_docs: |
  gen_pages.py
  api_refs.py
  README.md
  index.html
hooks:
  - docs/gen_pages.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
plugins:
  - search
  - autorefs
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            # the docstrings' Sphinx roles as cross-references (docs/api_refs.py)
            extensions:
              - docs/api_refs.py:RolesExtension
            docstring_style: numpy
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            heading_level: 3
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Outputs (figures, index, tables, animation): outputs.md
  - Scenario reference: scenarios.md
  - Tutorials:
      - Track your own path: tutorials/own-path.md
      - Check your gains: tutorials/check-gains.md
      - Tune: tutorials/tune.md
      - Run the online controller: tutorials/online.md
  - Reproduction report: reproduction.md
  - "Article notes: errata and open choices": article-notes.md
  - Robustness: robustness.md
  - "Benchmark: etsmc bench": bench.md
  - "Metrics: one definition of every number": metrics.md
  - "Extending etsmc: your own components": extending.md
  - Checks (theory calculator): checks.md
  - "Tuning: which gains, at what cost": tuning.md
  - Your robot (sensors, actuators, plants): stages.md
  - Online controller, python-control, Gymnasium: online.md
  - Studies:
      - Experiment 1 sensitivity: studies/exp1_sensitivity.md
      - Generalisation: studies/generalization.md
      - Actuator saturation: studies/saturation.md
      - Actuator faults: studies/faults.md
  - References: references.md
  - MuJoCo plant: mujoco.md
  - Equation index: equations.md
  - API reference: api.md  # replaced by one page per module (docs/gen_pages.py, on_config)
  - Changelog: changelog.md

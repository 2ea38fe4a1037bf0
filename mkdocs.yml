site_name: turbotrack
site_description: Model-based thrust estimation for aircraft gas turbines
repo_url: ""
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: readthedocs
nav:
  - Home: index.md
  - User guide:
      - Install and first steps: guide/install.md
      - Engine definitions: elements.md
      - Packaged engines:
          - Reference turbofan: engines/reference.md
          - Reference turbofan as a real engine: engines/reference-real.md
          - Turbojet: engines/turbojet.md
          - High-bypass turbofan: engines/hbtf.md
          - pyCycle's high-bypass turbofan: engines/pycycle-hbtf.md
      - Output names: outputs.md
      - Component maps: guide/maps.md
      - Scenarios and results: guide/scenarios.md
      - Estimators and plug-ins: guide/estimators.md
      - Linear models and interop: guide/linear.md
      - Studies: guide/studies.md
      - Batch runs: guide/batch.md
      - Command line: guide/cli.md
  - API reference:
      - turbotrack: api/index.md
      - Engine model: api/engine.md
      - Transients: api/transient.md
      - Linear models: api/linear.md
      - Estimators: api/estimation.md
      - Scenarios and runs: api/simulation.md
      - Maps: api/maps.md
      - Errors: api/errors.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
not_in_nav: |
  /make_outputs_table.py

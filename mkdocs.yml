# The emodel documentation site: `pip install -e '.[docs]'`, then `mkdocs serve` or
# `mkdocs build --strict` (tests/test_docs.py runs the strict build).  Tutorial pages are
# rendered from docs/tutorials/*.py by docs/hooks.py, with the outputs recorded when the
# notebooks last ran (python docs/tutorials/run.py, or the tutorial tests).
site_name: emodel
site_description: Battery-pack topology of a small electric aircraft, optimised together with its trajectory
docs_dir: docs
use_directory_urls: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.indexes
    - navigation.footer
    - content.code.copy
    - toc.follow

hooks:
  - docs/hooks.py

exclude_docs: |
  hooks.py
  tutorials/run.py
  __pycache__/

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences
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
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - tutorials/index.md
      - tutorials/01_ocp_to_nlp.md
      - tutorials/02_point_mass.md
      - tutorials/03_battery.md
      - tutorials/04_max_range.md
      - tutorials/05_transcriptions.md
      - tutorials/06_duals_costates.md
      - tutorials/07_topology.md
      - tutorials/08_your_mission.md
      - tutorials/09_payload_drop.md
      - tutorials/10_wind.md
      - tutorials/11_user_state.md
      - tutorials/12_hot_pack.md
      - Solutions:
          - tutorials/solutions/01_ocp_to_nlp.md
          - tutorials/solutions/02_point_mass.md
          - tutorials/solutions/03_battery.md
          - tutorials/solutions/04_max_range.md
          - tutorials/solutions/05_transcriptions.md
          - tutorials/solutions/06_duals_costates.md
          - tutorials/solutions/07_topology.md
          - tutorials/solutions/08_your_mission.md
          - tutorials/solutions/09_payload_drop.md
          - tutorials/solutions/10_wind.md
          - tutorials/solutions/11_user_state.md
          - tutorials/solutions/12_hot_pack.md
  - User guide:
      - guide/aircraft.md
      - guide/missions.md
      - guide/transcriptions.md
      - guide/cli.md
      - guide/sweeps.md
      - guide/solver.md
      - guide/components.md
      - guide/limits.md
      - guide/thermal.md
  - Formulation: MODEL.md
  - What the model shows:
      - The paper's tasks: results.md
      - Cells and campaigns: cells_and_campaigns.md
  - Findings: findings.md
  - Performance: performance.md
  - Backends: backends.md
  - From a laptop to a cluster: cluster.md
  - API reference:
      - reference/index.md
      - reference/api.md
      - reference/params.md
      - reference/mission.md
      - reference/dae.md
      - reference/solver.md
      - reference/studies.md
      - reference/search.md
      - reference/parallel.md
      - reference/components.md
      - reference/steady.md

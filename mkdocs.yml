site_name: rotbeam_env
site_description: A validated, batched nonlinear finite-element simulator of a rotating flexible composite beam, its uncertainty studies and Gymnasium environments.
docs_dir: docs
site_dir: build/site
strict: true
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2

nav:
  - Home: index.md
  - Model: model.md
  - Large motion: large_motion.md
  - Tip payload: payload.md
  - Integrator: integrator.md
  - Environments: environments.md
  - Studies: studies.md
  - Agents: agents.md
  - Benchmarks: benchmarks.md
  - Command line: cli.md
  - API reference:
      - rotbeam_env: api/toplevel.md
      - rotbeam_env.section: api/section.md
      - rotbeam_env.fem: api/fem.md
      - rotbeam_env.solver: api/solver.md
      - rotbeam_env.uq: api/uq.md
      - rotbeam_env.envs: api/envs.md
      - agents: api/agents.md
  - Changelog: changelog.md

# Documentation site: `mkdocs build --strict` (tests/test_docs.py builds it in CI; warnings are
# errors). Pages are Markdown under docs/; docs/hooks.py makes the API tree and fills the
# pages built from result files (benchmarks/results, validation tables, CHANGELOG.md).
# docs/publish.py copies the report's and the validation runs' tables into
# docs/validation/data/ (docs/validation/index.md says how).
site_name: rackdyn
site_description: Mesh stiffness and vehicle-track dynamics of rack-and-pinion railways
docs_dir: docs
site_dir: build/site
exclude_docs: |
  hooks.py
  publish.py
hooks:
  - docs/hooks.py
nav:
  - Home: index.md
  - Guide:
      - Commands: guide/commands.md
      - The case file: guide/case.md
      - What is refused: guide/refusals.md
      - Results, resume and caches: guide/results.md
      - Design studies: guide/studies.md
      - Drive configurations: guide/drives.md
      - The flexible track: guide/flexible_track.md
      - Rack systems: guide/rack_systems.md
      - Strength and life: guide/strength.md
      - The route file: guide/route.md
      - Descent and braking: guide/descent.md
  - Theory:
      - The system and its geometry: theory/system.md
      - Mesh stiffness: theory/stiffness.md
      - Solving the FE model: theory/fe_solution.md
      - Coupled dynamics: theory/dynamics.md
      - The flexible track: theory/flexible_track.md
      - Indices and the study's figures: theory/indices.md
      - Rack systems: theory/rack_systems.md
      - Strength and life: theory/strength.md
      - The line: theory/route.md
      - Curving in the dynamics: theory/curving.md
      - Descent and braking: theory/descent.md
      - The layout: theory/layout.md
  - Validation:
      - Overview: validation/index.md
      - Against the study: validation/study.md
      - The three stiffness methods: validation/stiffness.md
      - FE convergence: validation/fe_convergence.md
      - Dynamics checks: validation/dynamics.md
      - The flexible track: validation/flexible_track.md
      - Lateral behaviour: validation/lateral.md
      - Drive configurations: validation/drives.md
      - Design studies: validation/design_studies.md
  - Performance: performance.md
  - API reference: api.md
  - Changelog: changelog.md
theme:
  name: readthedocs
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [build/docs-api]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 2
            members_order: source
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

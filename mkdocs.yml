# The docs site: `mkdocs build --strict` (tests/docs/test_docs_site.py builds it in CI).
# Offline by design: no plugin that fetches at build time (no social cards, no privacy
# plugin), no web fonts (theme.font: false). docs/index.md says how the site is made.
site_name: cdpr-tmd
site_description: Tuned mass dampers for the out-of-plane vibration of planar cable-driven parallel robots
docs_dir: docs
strict: true
exclude_docs: |
  /_site/
hooks:
  - docs/_site/hooks.py
theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
validation:
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.details
plugins:
  - search
  - gallery:
      examples_dirs: examples/gallery
      gallery_dirs: docs/generated/gallery
      filename_pattern: /plot_
      within_subsection_order: FileNameSortKey
      download_all_examples: false
      abort_on_example_error: false
      only_warn_on_example_error: false
      show_memory: false
      reset_modules: [matplotlib]
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            extensions:
              - docs/_site/sphinx_roles.py:SphinxRoles
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            merge_init_into_class: true
            show_signature_annotations: false
            separate_signature: true
nav:
  - Start here:
      - index.md
      - The README: readme.md
      - User guide: guide.md
      - Parameters: parameters.md
      - The explorer: explorer.md
      - The self-check: self_check.md
  - Examples: generated/gallery
  - The paper's study:
      - The TMD sweep: sweep.md
      - The workspace maps: workspace.md
      - Settling time: settling.md
      - Calibration: calibration.md
      - The model's domain: model_domain.md
  - Studies beyond the paper:
      - Linear analysis and tunings: linear.md
      - Global optimisation: optimize.md
      - Several TMDs: several_tmds.md
      - The electromagnetic TMD: electromagnetic.md
      - Pretension: pretension.md
      - Frequency response: frequency.md
      - Loads: loads.md
      - Uncertainty: uncertainty.md
      - Pose-scheduled TMDs: adaptive.md
      - Friction in the TMD's guide: friction.md
  - Models:
      - Semi-active and active TMDs: semi_active.md
      - The 3-DOF platform: platform_3dof.md
      - The rigid body: rigid_body.md
      - An 8-cable robot with an EM TMD: eight_cable_em.md
  - Numerics: numerics.md
  - Scaling out: scaling.md
  - Architecture: architecture.md
  - API reference:
      - api/index.md
      - Model: api/model.md
      - Numerics: api/numerics.md
      - Configuration: api/config.md
      - Studies: api/studies.md
      - Output: api/output.md
      - Studies' declarations and workflows: api/catalog.md

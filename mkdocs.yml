# Documentation site of aeroplate.  Build offline with:
#   pip install -e '.[docs]' && mkdocs build --strict
site_name: aeroplate
site_description: >-
  Nonlinear aeroelastic gust response of a cantilevered plate wing: von Karman plate
  modes coupled to a discrete-time vortex lattice reduced to a few aerodynamic eigenmodes.
docs_dir: docs
site_dir: site
use_directory_urls: false

# docs/_hooks holds build code, not pages.
exclude_docs: |
  _hooks/

hooks:
  - docs/_hooks/aeroplate_docs.py

theme:
  name: mkdocs
  navigation_depth: 3

extra_css:
  - css/extra.css

nav:
  - Home: index.md
  - The model: model.md
  - The reference case: reference-case.md
  - Validation: validation.md
  - Imported modes: imported-modes.md
  - Command line: cli.md
  - Verification: verification.md
  - Known limits: limits.md
  - Reproducibility: reproducibility.md
  - Architecture: architecture.md
  - Flutter branches and LCO maps: flutter-branches.md
  - Harmonic balance: harmonic-balance.md
  - Correlation with measurements: measurements.md
  - Design gusts and turbulence: design-gusts.md
  - Parameter sweeps: sweeps.md
  - Reference figures: figures.md
  - Model-choice sensitivity: model-choices.md
  - Batched march: batched-march.md
  - Python API:
      - Overview: api/index.md
      - Case, geometry, errors: api/case.md
      - Structure: api/structure.md
      - Aerodynamics: api/aero.md
      - Gusts and signals: api/gusts-signals.md
      - Coupled system, analyses, studies: api/coupled.md
      - Figures and measured data: api/plots-measured.md

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - attr_list

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            docstring_section_style: table
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_root_toc_entry: true
            heading_level: 2
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: false
            show_signature_annotations: false
            merge_init_into_class: true
            show_submodules: false

# A page missing from the nav above is reported (info) but does not fail --strict, so that
# a page added by one change does not break the build before its nav entry lands.
validation:
  omitted_files: info
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

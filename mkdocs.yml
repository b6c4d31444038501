# Documentation site: `mkdocs build --strict` (CI) or `mkdocs serve` (live preview).
# Install the tools with `pip install -e ".[docs]"`.
site_name: edgeagree
site_description: >-
  Edge agreement of multi-agent systems with quantized measurements via the directed edge
  Laplacian: the paper's algebra, its stability certificate, fast simulations and sweeps.
site_url: https://edgeagree.readthedocs.io/
repo_url: https://github.com/edgeagree/edgeagree
repo_name: edgeagree/edgeagree
docs_dir: docs
exclude_docs: |
  overrides/
site_dir: site
strict: true

theme:
  name: material
  font: false  # system fonts: the site loads nothing from the network (no Google Fonts)
  custom_dir: docs/overrides  # the repository link without the GitHub API call
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

validation:
  # Pages by other engineers may link to files outside docs/ (source files, the README);
  # mkdocs cannot check those, so they are reported at INFO level, not as warnings.
  omitted_files: warn
  absolute_links: info
  unrecognized_links: info
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true

# Math is converted to MathML at build time (hooks/mathml.py): no script, no CDN, offline.
hooks:
  - hooks/mathml.py
  # the tutorials' and the reproduction's figures, drawn at build time (nothing committed)
  - hooks/figures.py
  # the example notebook as a page, executed at build time (nbclient, nbconvert)
  - hooks/notebook.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_signature_annotations: true
            separate_signature: true
            # signatures formatted by ruff (the docs extra), wrapped at the package's line length
            line_length: 100
            signature_crossrefs: true
            members_order: source
            filters: ["!^_"]
            show_if_no_docstring: true
            merge_init_into_class: true
            heading_level: 2

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Reproducing the paper: reproduction.md
  - Tutorials:
      - tutorials/index.md
      - Your own graph: tutorials/own-graph.md
      - Your own agent model: tutorials/own-model.md
      - Choosing sigma: tutorials/choose-sigma.md
      - Quantization-step sweep: tutorials/sweep.md
      - Reading results with xarray: tutorials/xarray.md
      - In a notebook: tutorials/notebook.md
  - Theory:
      - The edge-space view: edge-space.md
      - Conventions: conventions.md
      - Theorem 1, computed: theory.md
      - Errata: errata.md
      - Tight LMI certificates: lmi.md
  - Architecture: architecture.md
  - Engine guides:
      - Simulation engine: simulation.md
      - Exact switching (event engine): events.md
      - Sweeps: sweeps.md
  - How-to:
      - howto/index.md
      - Incidence sign vs networkx and MATLAB: howto/incidence-sign.md
      - Fixed steps on a discontinuous field: howto/fixed-step.md
      - Reproducible runs: howto/reproducible.md
      - Resume a killed sweep: howto/resume-sweep.md
      - What is refused, and the size limits: howto/refusals.md
  - API reference:
      - api/index.md
      - errors: api/errors.md
      - paper: api/paper.md
      - graph: api/graph.md
      - edgespace: api/edgespace.md
      - scenario: api/scenario.md
      - quantizers: api/quantizers.md
      - models: api/models.md
      - integrators: api/integrators.md
      - simulation: api/simulation.md
      - reorder: api/reorder.md
      - metrics: api/metrics.md
      - theory: api/theory.md
      - sweep: api/sweep.md
      - reproduction: api/reproduction.md
      - plots: api/plots.md
  - Benchmarks: benchmarks.md

site_name: tricontact
site_description: One body translating over a flexible body through three moving contact points
repo_url: https://github.com/tricontact/tricontact
docs_dir: docs
# Build: .venv/bin/python -m mkdocs build --strict (pip install -e ".[docs]"); preview: python -m mkdocs serve
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
  palette:
    scheme: default
exclude_docs: |
  gen_*.py
hooks:
  - docs/gen_reference.py
# Strict mode turns every warning into an error: links to missing pages or anchors fail the build.
validation:
  nav:
    omitted_files: info
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          # the installed layout (tricontact.sim from sim/, ...) as symlinks, made by docs/gen_reference.py
          paths: [build/docs-pkg]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: false
            heading_level: 3
            members_order: source
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Examples: examples.md
  - Using it:
      - The web UI: web-ui.md
      - "The web UI: design": web-app.md
      - The command line: command-line.md
      - The scene file: scene-file.md
      - Notebooks: notebooks.md
      - Python API: api.md
  - Theory:
      - Conventions and idealisations: theory.md
      - The paper's equations in the code: equations.md
      - The constrained trigonometric step: trig-step.md
  - Models:
      - General bodies: bodies.md
      - Planar contact: planar.md
      - A moving base: base-motion.md
      - The Mobile Transporter: mt-truss.md
      - The moving load: moving-load.md
      - "Your own FE model": fe-import.md
  - Methods and accuracy: methods.md
  - Performance:
      - Speed and scale: performance.md
      - "Speed: measurements": speed.md
  - Validation: validation.md
  - Reliability: reliability.md
  - Architecture: architecture.md

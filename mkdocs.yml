site_name: aerotow
site_description: Cooperative aerial manipulation and transport with cable-suspended payloads
docs_dir: docs
site_dir: site
# the site opens from the file system: plain .html links, no web fonts, search bundled offline
use_directory_urls: false
theme:
  name: material
  font: false
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      primary: indigo
plugins:
  - search
  - offline
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
hooks:
  - docs/hooks/reference.py
  - docs/hooks/benchmarks.py
  - docs/hooks/layers.py
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
exclude_docs: |
  hooks/
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Tutorials:
      - Reproduce the paper: tutorials/reproduce-the-paper.md
      - Plan and fly your own transport: tutorials/plan-and-fly.md
      - Sweep a parameter: tutorials/sweep.md
      - Use aerotow from Python: tutorials/python.md
  - Guide:
      - Command line: cli.md
      - Mechanics: mechanics.md
      - The simulator: simulator.md
      - The paper's experiments: experiments.md
      - Planning in Q_M: planning.md
      - 3D replay and reports: replay.md
      - Campaigns: campaigns.md
      - Learning environments: envs.md
      - File formats: formats.md
      - Bad input and limits: bad-input.md
  - Benchmarks: benchmarks.md
  - Findings about the paper: findings.md
  - Design: design.md
  - API reference:
      - aerotow: reference/index.md
      - model: reference/model.md
      - statics: reference/statics.md
      - vehicle: reference/vehicle.md
      - control: reference/control.md
      - sim: reference/sim.md
      - plan: reference/plan.md
      - campaign: reference/campaign.md
      - envs: reference/envs.md
      - report: reference/report.md
extra:
  # the offline plugin would add this shim from a CDN; the vendored copy keeps the site offline
  polyfills:
    - assets/iframe-worker-shim.js

site_name: rex — explain vehicle routes
site_description: Why did the vehicle go from B to C here, and not to D?
docs_dir: docs
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
nav:
  - Home: index.md
  - Architecture: architecture.md
  - Problems and solvers: problems.md
  - Solver notes: solvers.md
  - Explanations and the app: explanations.md
  - Datasets: datasets.md
  - Dataset settings: dataset-settings.md
  - Training and Table 1: training.md
  - Experiments and shipped models: experiments.md
  - Operations: operations.md
  - Guarantees: guarantees.md
  - Benchmarks: benchmarks.md
  - API: api.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 3
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true

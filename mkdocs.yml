site_name: stylewarp
site_description: Time-align motion-capture takes performed in different styles
docs_dir: docs
# Built into target/ (git ignores it, beside the Rust build); CI builds into a temporary folder.
site_dir: target/site
strict: true
exclude_docs: |
  _ext/
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Methods and workflows: methods.md
  - Using an alignment: using-alignments.md
  - API reference: api.md
  - Evaluation: evaluation.md
  - Performance: performance.md
  - Limits: limits.md
  - File formats: file-formats.md
  - The Rust crate: rust.md
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.superfences
  - pymdownx.highlight
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [python]
          options:
            docstring_style: google
            extensions:
              - docs/_ext/griffe_stylewarp.py:StylewarpDocstrings
            show_source: false
            merge_init_into_class: true
            members_order: source
            show_root_heading: true
            heading_level: 3
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

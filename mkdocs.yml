site_name: stylewarp
site_description: Time-align motion-capture takes performed in different styles
repo_url: ""
docs_dir: docs
strict: true
exclude_docs: |
  _ext/
nav:
  - Home: index.md
  - API reference: api.md
theme:
  name: material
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
            members_order: source
            show_root_heading: true
            heading_level: 3
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

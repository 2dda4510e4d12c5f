# The documentation site: `make docs` builds it into site/ with --strict (a broken link or a page missing
# from the nav fails the build; tests/test_docs.py builds it too). The HTTP reference is made at build time
# from the api's OpenAPI document (docs/hooks/http_reference.py).
site_name: swarmevo
site_description: Distributed evolution service for evolutionary swarm robotics
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  font: false  # no web fonts fetched: the site works offline
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
hooks:
  - docs/hooks/http_reference.py
exclude_docs: |
  hooks/
  clients/
  results/**/comparison*.db
# A link to a missing page or anchor fails the build. The committed reports link their own folders
# (champions/, probes/), which are files of the checkout, not pages: those are left as they are.
validation:
  omitted_files: warn
  not_found: warn
  absolute_links: warn
  unrecognized_links: info
  anchors: warn
not_in_nav: |
  results/
nav:
  - Overview: index.md
  - The first five minutes: tour.md
  - User guide:
      - Command line: guide/cli.md
      - Experiments and analyses: guide/experiments.md
      - The service: guide/service.md
      - Results: guide/results.md
  - Cluster and deployment: deployment.md
  - A lab's own cluster: lab-cluster.md
  - Speed: speed.md
  - HTTP reference: http.md
  - The small preset's comparison:
      - Report: results/small/README.md
      - Protocol: results/small/PROTOCOL.md

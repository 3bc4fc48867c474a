site_name: RoboFlag tournament
site_description: Plugin-based strategy tournaments for the RoboFlag game - LP path planning with adversaries.
docs_dir: docs
exclude_docs: |
  hooks/
strict: true

theme:
  name: material
  features:
    - content.code.copy
    - navigation.sections
    - navigation.top
    - search.highlight

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

hooks:
  - docs/hooks/cli_reference.py

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            show_root_heading: true
            show_root_full_path: true
            show_source: false
            members_order: source
            docstring_options:
              warn_unknown_params: false
              warn_missing_types: false

nav:
  - Home: index.md
  - Tutorials:
      - A five-minute tour: tour.md
      - Writing a strategy: writing-a-strategy.md
  - How-to guides:
      - Running tournaments: tournaments.md
      - Arena files: arena-files.md
      - Reports and benchmarks: reports.md
      - Watching matches (view, serve): viewer.md
      - Entering strategies and leagues: league.md
      - Learning agents: learning-agents.md
      - Contributing: contributing.md
  - Reference:
      - Commands: cli.md
      - API: api.md
      - Built-in strategies and predictors: strategies.md
  - Explanation:
      - Architecture: architecture.md
      - The game: game.md
      - The thesis: thesis.md
      - The two engines: engines.md
      - Storage: storage.md
      - Scaling the distributed engine: scaling.md
      - Trust and isolation: trust.md
  - Findings:
      - The LP planners: findings/lp-planners.md
      - Stronger attacks: findings/stronger-attacks.md
      - Stronger defenses: findings/stronger-defenses.md
      - Lag: findings/lag.md
      - The league: findings/league.md
      - Where the CPU goes: findings/cpu.md

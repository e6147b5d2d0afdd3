site_name: ropeplan
site_description: Topology-aware manipulation planning with ropes, cables and hoses
theme:
  name: material
docs_dir: docs
exclude_docs: |
  results*/
nav:
  - The protocol: protocol.md
  - Results: RESULTS.md
  - Topology: topology.md
  - Simulation: sim.md
  - Control: control.md
  - Planning: planning.md
  - Tasks: tasks.md
  - Methods: methods.md
  - Robots: robots.md
  - Scenes: scenes.md
  - Replays: replay.md
  - Environments: envs.md
  - Benchmarks: bench.md
  - Performance: performance.md
  - Reliability: reliability.md
  - Layout: layout.md
  - API reference: api.md
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: google
            show_source: false

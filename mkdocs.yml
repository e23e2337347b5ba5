site_name: tremor-rig
site_description: A simulated 6-RSS Stewart platform that reproduces wrist tremor, to test tremor-suppression devices
docs_dir: docs
strict: true
theme:
  name: readthedocs
hooks:
  - docs/hooks.py
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            heading_level: 3
            members_order: source
# Pages that other work adds (actuators, recordings, benchmark, safety, testing) are
# listed here already: docs/hooks.py drops an entry whose file does not exist yet, so the
# strict build passes before and after they land.
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Replay and emulate: modes.md
  - Workspace map: workspace.md
  - Scenario reference: scenario-reference.md
  - Recording formats: recording-formats.md
  - Recordings: recordings.md
  - Actuators: actuators.md
  - Writing a device plug-in: plugins.md
  - Devices on the rig: devices-on-the-rig.md
  - Python API: python-api.md
  - Architecture: architecture.md
  - Physics and its limits: physics.md
  - Benchmark: benchmark.md
  - Output safety: safety.md
  - Performance: performance.md
  - Long runs: long-runs.md
  - Testing: testing.md

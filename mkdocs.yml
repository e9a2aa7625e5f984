site_name: harpy_wbc
site_description: Optimization-based whole-body control for Harpy, a thruster-assisted biped
docs_dir: docs
site_dir: site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            heading_level: 2
            members_order: source
            show_signature_annotations: true
            separate_signature: true
nav:
  - Home: index.md
  - Install: install.md
  - First replay: quickstart.md
  - Concepts:
      - The stack: stack.md
      - The robot model: robot_model.md
      - Kinematics: kinematics.md
      - The thesis's pipeline: gait.md
      - The simulated plant: plant.md
      - The base-state estimator: estimator.md
      - The whole-body QP and the ERG: wbc.md
      - The LIP and its MPC: mpc.md
      - "Locomotion: MPC -> walker -> QP": locomotion.md
      - Replays, logs and plots: visual.md
  - Scenarios:
      - drop-walk: scenarios/drop-walk.md
      - trot-capture: scenarios/trot-capture.md
      - stand: scenarios/stand.md
      - walk: scenarios/walk.md
      - slope: scenarios/slope.md
      - jump: scenarios/jump.md
      - push: scenarios/push.md
      - lunar: scenarios/lunar.md
      - thruster-failure: scenarios/thruster-failure.md
  - Campaigns: campaigns.md
  - Results: results.md
  - Ablations: ablations.md
  - Command line and metrics: cli.md
  - Benchmarks: bench.md
  - API reference: api.md

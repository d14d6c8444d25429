# The documentation site: `mkdocs build --strict` (pip install -e '.[docs]') writes it to out/site/.
site_name: mmaco-gcs
site_description: Cooperative multi-UAV path planning (MMACO-DE) and a MAVLink ground station with mock vehicles
docs_dir: docs
site_dir: out/site   # out/ is git-ignored
theme:
  name: mkdocs
# the generator script is not a page
exclude_docs: |
  gen_cli.py
  make_pictures.py
markdown_extensions:
  - tables
  - toc:
      permalink: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Scenario format: scenario.md
  - The planner: planner.md
  - Threats in flight: dynamic.md
  - Missions and files: missions.md
  - Uploading: uploader.md
  - Mock vehicles: mock.md
  - Replay and checks: replay.md
  - Real SITL: sitl.md
  - Operating a fleet: operator.md
  - Pictures: pictures.md
  - The map in the browser: view.md
  - Sweeps: sweep.md
  - Tests: tests.md
  - The gcs command: cli.md
  - Where the code is: modules.md

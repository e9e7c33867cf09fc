# Smoke profile: overrides merged onto params.yaml by `python -m stages.profile smoke`
# (tests run the whole DAG with it in a temporary copy of the repo).
grasp_check:
  max_objects: 6
  hold_s: 0.5
bench:
  ticks: 60
  repeats: 2

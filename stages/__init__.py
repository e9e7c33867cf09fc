"""One module per `dvc.yaml` stage: each reads params.yaml, does its work through `pipeline`, and writes its outputs and report."""

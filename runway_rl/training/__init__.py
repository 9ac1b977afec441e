"""The training run: config schema and validation, collectors, checkpoints, loggers, artefacts."""

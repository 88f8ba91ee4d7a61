"""Training: the Hydra-composed run (``train(cfg)``), DAgger and the training callbacks."""

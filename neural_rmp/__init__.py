"""neural_rmp: Neural Autonomous Navigation with Riemannian Motion Policy, in plain Python."""

__version__ = "0.1.0"

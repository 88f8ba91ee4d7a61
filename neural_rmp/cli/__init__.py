"""The command-line entry points (``train.py``, ``evaluate.py``, ``export_tensorrt.py`` at the top
of a source checkout, and the installed ``neural-rmp-*`` console scripts): Hydra mains that
turn a bad config into one line and exit status 2."""

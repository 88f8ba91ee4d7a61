"""Train a network head (rmp | depth | controls) with Lightning, Hydra and DAgger.

The command itself is neural_rmp/cli/train.py (installed as a console script too)."""

from neural_rmp.cli.train import main

if __name__ == "__main__":
    main()

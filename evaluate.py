"""Closed-loop evaluation (the paper's Table 1 protocol): ``python evaluate.py agent=expert``.

The command itself is neural_rmp/cli/evaluate.py (installed as a console script too)."""

from neural_rmp.cli.evaluate import main

if __name__ == "__main__":
    main()

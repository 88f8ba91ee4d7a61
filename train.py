"""Train a network head (rmp | depth | controls) with Lightning, Hydra and DAgger.

Not built yet: it needs the dataset (HDF5 shards, issue 4) and the networks and training loop
(issue 5). It exits with one line saying so and runs nothing.
"""

import sys

if __name__ == "__main__":
    print("train.py: not built yet — needs the HDF5 dataset (issue 4) and the networks with "
          "Lightning training and DAgger (issue 5); nothing was run.", file=sys.stderr)
    sys.exit(2)

"""Train a network head (rmp | depth | controls) with Lightning, Hydra and DAgger.

    python train.py experiment=smoke                   # seconds: the test suite's run
    python train.py experiment=cpu model=rmp           # a working agent on 2 CPU cores
    python train.py -m experiment=cpu model=rmp,depth,controls
    python train.py experiment=cpu model=rmp ckpt_path=last          # resume
    python train.py experiment=paper trainer=gpu                     # the paper's scale

The configured data (``data=``) is generated first when its shards are missing. Each run
writes runs/NAME/TIME/: checkpoints/{last,best}.ckpt, tensorboard/, config.yaml, metrics.json.
"""

from neural_rmp.cli.train import main

if __name__ == "__main__":
    main()

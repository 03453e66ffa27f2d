"""Training of the SPLICE network (never imported at inference time).

Public API::

    from splice_neural.train import TrainConfig, AugmentConfig, Trainer

    trainer = Trainer(TrainConfig(minutes=90), train_records, val_records, "runs/x")
    summary = trainer.run()

See ``docs/training/README.md`` for the command line and the recommended run.
"""

from splice_neural.train.config import AugmentConfig, TrainConfig
from splice_neural.train.trainer import Trainer

__all__ = ["AugmentConfig", "TrainConfig", "Trainer"]

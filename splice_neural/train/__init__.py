"""Training of the SPLICE network (never imported at inference time).

Public API::

    from splice_neural.train import TrainConfig, AugmentConfig, Trainer

    trainer = Trainer(TrainConfig(minutes=90), train_records, val_records, "runs/x")
    summary = trainer.run()

See ``docs/training/README.md`` for the command line and the recommended run. Names
import their module on first use, so the command line's options load without torch.
"""

from typing import TYPE_CHECKING

from splice_core.lazy_exports import lazy_exports

_EXPORTS = {"AugmentConfig": ".config", "TrainConfig": ".config", "Trainer": ".trainer"}
__all__ = ["AugmentConfig", "TrainConfig", "Trainer"]
__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)

if TYPE_CHECKING:
    from splice_neural.train.config import AugmentConfig, TrainConfig
    from splice_neural.train.trainer import Trainer

"""The built-in edit operations, registered as a SPLICE plugin like any third-party one."""

from __future__ import annotations

from splice_core.plugins import hookimpl
from splice_ops.copy import CopyOp
from splice_ops.delete import DeleteOp
from splice_ops.interpolate import InterpolateOp
from splice_ops.mix import MixOp
from splice_ops.move import MoveOp
from splice_ops.refine import RefineOp
from splice_ops.rotate import RotateOp
from splice_ops.scale import ScaleOp
from splice_ops.vary import VaryOp

__all__ = ["CopyOp", "DeleteOp", "InterpolateOp", "MixOp", "MoveOp", "RefineOp", "RotateOp", "ScaleOp", "VaryOp"]


@hookimpl
def splice_register_ops() -> list[type]:
    return [MoveOp, RotateOp, ScaleOp, CopyOp, DeleteOp, MixOp, InterpolateOp, RefineOp, VaryOp]

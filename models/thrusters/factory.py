"""Build a thruster model by kind: the one list of the kinds."""

from __future__ import annotations

from types import MappingProxyType

from models.errors import UnknownNameError
from models.thrusters.base import ParamsLike, ThrusterModel, param_list
from models.thrusters.first_order import FirstOrderThruster
from models.thrusters.healey import HealeyThruster
from models.thrusters.ideal import IdealThruster

__all__ = ["THRUSTER_MODEL_KINDS", "make_thruster_model"]

_MODELS: MappingProxyType[str, type[ThrusterModel]] = MappingProxyType(
    {m.kind: m for m in (HealeyThruster, FirstOrderThruster, IdealThruster)}
)

#: Model kinds accepted by :func:`make_thruster_model`.
THRUSTER_MODEL_KINDS: tuple[str, ...] = tuple(_MODELS)


def make_thruster_model(kind: str, params: ParamsLike | None = None, n: int = 1) -> ThrusterModel:
    """Build a thruster model by kind.

    Parameters
    ----------
    kind
        ``"healey"`` (:class:`HealeyThruster`), ``"first-order"``
        (:class:`FirstOrderThruster`, time constant and power from ``params``) or
        ``"ideal"`` (:class:`IdealThruster`, delivered = commanded).
    params
        :class:`~models.thrusters.ThrusterParams`, a sequence of ``n`` of them, or a preset
        name; default ``"tecnadyne-2010"``.
    n
        Number of thrusters.

    Raises
    ------
    UnknownNameError
        For an unknown ``kind`` or preset name (the message lists the valid ones).
    """
    if kind not in _MODELS:
        raise UnknownNameError(
            f"unknown thruster model kind {kind!r}; available: {list(THRUSTER_MODEL_KINDS)}",
            field="thruster_model",
        )
    return _MODELS[kind].from_params(param_list(params, n), n)

"""The signal classes keep the dataclass semantics with their direct-slot ``__init__``."""

from __future__ import annotations

import dataclasses
import inspect
import pickle

import pytest

from borea_sim import signals
from borea_sim.signals import ENVELOPE_OK, ENVELOPE_TILT_LIMITED, EmcCommand, GuidanceState


def _classes() -> list[type]:
    return [c for c in vars(signals).values() if isinstance(c, type) and dataclasses.is_dataclass(c)]


def test_every_signal_class_has_the_direct_init_with_the_dataclass_signature():
    assert len(_classes()) == 10
    for cls in _classes():
        params = list(inspect.signature(cls).parameters.values())
        assert [p.name for p in params] == [f.name for f in dataclasses.fields(cls)]
        assert [p.default for p in params] == [inspect.Parameter.empty if f.default is dataclasses.MISSING
                                               else f.default for f in dataclasses.fields(cls)]
        assert cls.__init__.__qualname__ == f"{cls.__qualname__}.__init__"


def test_direct_init_stores_the_fields_and_the_class_stays_a_frozen_dataclass():
    args = (7, (1.0, 2.0, 3.0), (0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (0.5, 0.0, 0.0), (0.0, 0.0, 0.0), 0.25,
            (1.0, 2.0, 3.0), 1, 0, 4.0)
    g = GuidanceState(*args)
    assert dataclasses.astuple(g) == (*args, ENVELOPE_OK)          # the default
    assert GuidanceState(*args, envelope=ENVELOPE_TILT_LIMITED).envelope == ENVELOPE_TILT_LIMITED
    kw = dict(zip([f.name for f in dataclasses.fields(GuidanceState)], args, strict=False))
    assert GuidanceState(**kw) == g and hash(GuidanceState(**kw)) == hash(g)
    assert pickle.loads(pickle.dumps(g)) == g
    assert dataclasses.replace(g, yaw_rad=1.0).yaw_rad == 1.0 and g.yaw_rad == 0.25
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.yaw_rad = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        EmcCommand(1, 2.0, 3.0)  # type: ignore[call-arg]
    assert repr(EmcCommand(1, 2.0, 3.0, (0.0, 0.0), 0.0)).startswith("EmcCommand(stamp_ns=1, ")

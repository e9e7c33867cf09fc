"""Hand models: one constants module per hand, all read by the builder in pipeline/sim/hand.py."""

from pipeline.sim.hands.coupled_constants import COUPLED6
from pipeline.sim.hands.spec import HandSpec
from pipeline.sim.hands.xhand_constants import XHAND

HANDS: dict[str, HandSpec] = {XHAND.name: XHAND, COUPLED6.name: COUPLED6}

__all__ = ["HANDS", "HandSpec", "XHAND", "COUPLED6"]

"""The kinds of household-like object the catalog draws from: shape family, size ranges, material, colours.

Ranges are in metres (full extents, radii or lengths as each family names them, see object_geometry),
densities in kg/m^3 (of the solid the primitives model: a cup or bottle is a solid body, so its density
is its real mass over its outer volume). `pool` says where a kind may appear:
  household -> arm_train and hand_train (the paper's common household objects),
  hand      -> hand_train (and as new variants in unseen),
  novel     -> unseen only (kinds, and the dumbbell and spool families, never seen in training).
PROCEDURAL_KINDS (pool procedural) are not catalog kinds: plain primitives with broad ranges that the
base model's pretraining corpus adds to hand_train (objects.make_procedural, split "procedural").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

Pool = Literal["household", "hand", "novel", "procedural"]
Range = tuple[float, float]

# Named colours used in language instructions: RGBA in [0, 1].
PALETTE: dict[str, tuple[float, float, float, float]] = {
    "red": (0.85, 0.12, 0.10, 1.0),
    "orange": (0.95, 0.50, 0.08, 1.0),
    "yellow": (0.95, 0.85, 0.15, 1.0),
    "green": (0.20, 0.65, 0.20, 1.0),
    "blue": (0.15, 0.35, 0.85, 1.0),
    "purple": (0.50, 0.20, 0.65, 1.0),
    "pink": (0.95, 0.50, 0.70, 1.0),
    "white": (0.92, 0.92, 0.90, 1.0),
    "black": (0.08, 0.08, 0.08, 1.0),
    "grey": (0.50, 0.50, 0.52, 1.0),
    "brown": (0.50, 0.30, 0.12, 1.0),
    "cyan": (0.10, 0.75, 0.80, 1.0),
}


@dataclass(frozen=True)
class KindSpec:
    """One kind of object: `dims` are sampled uniformly; `same` copies one dim to another (a cube,
    a spheroid); `fixed` holds non-numeric settings (a tool's head type)."""

    kind: str
    family: str
    pool: Pool
    dims: dict[str, Range]
    density: Range
    friction: Range
    colours: tuple[str, ...] = tuple(PALETTE)
    same: dict[str, str] = field(default_factory=dict)
    fixed: dict[str, str] = field(default_factory=dict)


_k = KindSpec  # short alias for the table below
_APPLE_COLOURS = ("red", "green", "yellow")
SPHEROID = {"rz": "ry"}

KINDS: tuple[KindSpec, ...] = (
    # boxes (x >= y across, z tall)
    _k("cereal box", "box", "household", {"x": (0.09, 0.12), "y": (0.045, 0.06), "z": (0.10, 0.12)}, (120, 200), (0.5, 0.8)),
    _k("tea box", "box", "household", {"x": (0.07, 0.10), "y": (0.05, 0.07), "z": (0.05, 0.07)}, (150, 300), (0.5, 0.8)),
    _k("juice carton", "box", "household", {"x": (0.05, 0.065), "y": (0.04, 0.055), "z": (0.09, 0.12)}, (700, 1000), (0.6, 0.9)),
    _k("sponge", "box", "hand", {"x": (0.08, 0.11), "y": (0.05, 0.07), "z": (0.025, 0.04)}, (100, 150), (0.9, 1.2)),
    _k("soap bar", "box", "hand", {"x": (0.07, 0.09), "y": (0.045, 0.06), "z": (0.025, 0.035)}, (900, 1100), (0.4, 0.6)),
    _k("toy block", "box", "hand", {"x": (0.035, 0.05), "y": (0.035, 0.05), "z": (0.035, 0.05)}, (500, 800), (0.5, 0.8)),
    _k("dice", "box", "hand", {"x": (0.03, 0.035)}, (500, 800), (0.5, 0.8), same={"y": "x", "z": "x"}),
    _k("tissue box", "box", "novel", {"x": (0.10, 0.12), "y": (0.06, 0.075), "z": (0.06, 0.08)}, (100, 150), (0.6, 0.9)),
    _k("butter block", "box", "novel", {"x": (0.09, 0.11), "y": (0.045, 0.055), "z": (0.03, 0.04)}, (900, 950), (0.4, 0.6), ("yellow", "white")),
    # cylinders (upright)
    _k("soup can", "cylinder", "household", {"radius": (0.033, 0.038), "height": (0.09, 0.11)}, (900, 1100), (0.6, 0.9)),
    _k("soda can", "cylinder", "household", {"radius": (0.031, 0.033), "height": (0.11, 0.12)}, (850, 1050), (0.5, 0.8)),
    _k("tuna can", "cylinder", "hand", {"radius": (0.036, 0.04), "height": (0.035, 0.045)}, (800, 1000), (0.5, 0.8)),
    _k("spice jar", "cylinder", "hand", {"radius": (0.02, 0.025), "height": (0.08, 0.10)}, (500, 800), (0.5, 0.8)),
    _k("candle", "cylinder", "hand", {"radius": (0.025, 0.035), "height": (0.05, 0.10)}, (850, 950), (0.4, 0.6)),
    _k("pill bottle", "cylinder", "hand", {"radius": (0.015, 0.02), "height": (0.06, 0.08)}, (200, 400), (0.5, 0.8)),
    _k("jam jar", "cylinder", "novel", {"radius": (0.03, 0.035), "height": (0.07, 0.09)}, (1000, 1300), (0.4, 0.6)),
    _k("chip tube", "cylinder", "novel", {"radius": (0.035, 0.038), "height": (0.11, 0.12)}, (200, 300), (0.5, 0.8)),
    # bottles (upright: body + neck)
    _k("water bottle", "bottle", "household", {"radius": (0.03, 0.035), "body_height": (0.07, 0.09), "neck_radius": (0.012, 0.015), "neck_height": (0.02, 0.03)}, (700, 950), (0.5, 0.8)),
    _k("ketchup bottle", "bottle", "household", {"radius": (0.028, 0.034), "body_height": (0.07, 0.085), "neck_radius": (0.01, 0.013), "neck_height": (0.015, 0.025)}, (800, 1100), (0.5, 0.8)),
    _k("shampoo bottle", "bottle", "hand", {"radius": (0.025, 0.03), "body_height": (0.08, 0.095), "neck_radius": (0.008, 0.011), "neck_height": (0.012, 0.02)}, (800, 1000), (0.4, 0.7)),
    _k("vinegar bottle", "bottle", "hand", {"radius": (0.022, 0.027), "body_height": (0.06, 0.075), "neck_radius": (0.008, 0.01), "neck_height": (0.03, 0.04)}, (900, 1200), (0.4, 0.6)),
    _k("hot sauce bottle", "bottle", "novel", {"radius": (0.016, 0.02), "body_height": (0.06, 0.075), "neck_radius": (0.007, 0.009), "neck_height": (0.025, 0.035)}, (1000, 1200), (0.4, 0.6)),
    _k("perfume bottle", "bottle", "novel", {"radius": (0.025, 0.03), "body_height": (0.045, 0.06), "neck_radius": (0.01, 0.012), "neck_height": (0.01, 0.015)}, (1200, 1500), (0.4, 0.5)),
    # cups (solid: base + wider rim band)
    _k("paper cup", "cup", "household", {"radius": (0.024, 0.028), "height": (0.08, 0.10), "rim_radius": (0.031, 0.037), "rim_height": (0.01, 0.015)}, (100, 200), (0.5, 0.8)),
    _k("drinking glass", "cup", "hand", {"radius": (0.028, 0.032), "height": (0.09, 0.11), "rim_radius": (0.033, 0.037), "rim_height": (0.02, 0.03)}, (500, 700), (0.4, 0.6)),
    _k("plastic cup", "cup", "hand", {"radius": (0.025, 0.03), "height": (0.07, 0.09), "rim_radius": (0.032, 0.036), "rim_height": (0.008, 0.012)}, (100, 200), (0.4, 0.6)),
    _k("yogurt cup", "cup", "novel", {"radius": (0.028, 0.032), "height": (0.06, 0.075), "rim_radius": (0.034, 0.038), "rim_height": (0.006, 0.01)}, (700, 1000), (0.5, 0.7)),
    _k("flower pot", "cup", "novel", {"radius": (0.025, 0.03), "height": (0.06, 0.08), "rim_radius": (0.033, 0.038), "rim_height": (0.015, 0.02)}, (800, 1100), (0.7, 1.0)),
    # mugs (body + three-capsule handle on +x)
    _k("mug", "mug", "household", {"radius": (0.035, 0.04), "height": (0.085, 0.10), "handle_reach": (0.02, 0.025), "handle_height": (0.045, 0.06), "handle_radius": (0.005, 0.006)}, (550, 750), (0.5, 0.8)),
    _k("espresso cup", "mug", "hand", {"radius": (0.024, 0.028), "height": (0.05, 0.06), "handle_reach": (0.012, 0.016), "handle_height": (0.025, 0.03), "handle_radius": (0.004, 0.005)}, (600, 900), (0.5, 0.8)),
    _k("enamel mug", "mug", "hand", {"radius": (0.033, 0.037), "height": (0.07, 0.085), "handle_reach": (0.018, 0.022), "handle_height": (0.04, 0.05), "handle_radius": (0.004, 0.005)}, (300, 500), (0.4, 0.7)),
    _k("beer stein", "mug", "novel", {"radius": (0.035, 0.038), "height": (0.11, 0.12), "handle_reach": (0.02, 0.025), "handle_height": (0.06, 0.075), "handle_radius": (0.006, 0.007)}, (800, 1000), (0.5, 0.8)),
    # spheres
    _k("apple", "sphere", "household", {"radius": (0.035, 0.04)}, (750, 850), (0.5, 0.8), _APPLE_COLOURS),
    _k("tangerine", "sphere", "household", {"radius": (0.028, 0.035)}, (850, 950), (0.6, 0.9), ("orange", "yellow", "green")),
    _k("tennis ball", "sphere", "hand", {"radius": (0.033, 0.034)}, (330, 380), (0.8, 1.1)),
    _k("golf ball", "sphere", "hand", {"radius": (0.021, 0.0215)}, (1100, 1150), (0.5, 0.7)),
    _k("ping pong ball", "sphere", "hand", {"radius": (0.02, 0.02)}, (100, 150), (0.4, 0.5)),
    _k("rubber ball", "sphere", "hand", {"radius": (0.02, 0.03)}, (900, 1200), (0.9, 1.2)),
    _k("baseball", "sphere", "novel", {"radius": (0.036, 0.037)}, (700, 750), (0.7, 0.9), ("white", "grey")),
    _k("billiard ball", "sphere", "novel", {"radius": (0.028, 0.029)}, (1400, 1500), (0.4, 0.5)),
    _k("peach", "sphere", "novel", {"radius": (0.03, 0.035)}, (900, 1000), (0.7, 1.0), ("orange", "pink", "yellow")),
    # ellipsoids (fruit-like, lying on the shortest axis)
    _k("lemon", "ellipsoid", "household", {"rx": (0.035, 0.04), "ry": (0.026, 0.03)}, (900, 1000), (0.5, 0.8), ("yellow", "green"), same=SPHEROID),
    _k("egg", "ellipsoid", "hand", {"rx": (0.028, 0.031), "ry": (0.021, 0.023)}, (1030, 1090), (0.4, 0.6), ("white", "brown"), same=SPHEROID),
    _k("potato", "ellipsoid", "hand", {"rx": (0.04, 0.055), "ry": (0.03, 0.035), "rz": (0.025, 0.03)}, (1050, 1100), (0.6, 0.9), ("brown", "yellow", "red", "purple")),
    _k("avocado", "ellipsoid", "hand", {"rx": (0.045, 0.055), "ry": (0.032, 0.037)}, (900, 1000), (0.5, 0.8), ("green", "black", "brown"), same=SPHEROID),
    _k("kiwi", "ellipsoid", "hand", {"rx": (0.03, 0.035), "ry": (0.024, 0.027)}, (1000, 1080), (0.7, 1.0), ("brown", "green"), same=SPHEROID),
    _k("mango", "ellipsoid", "novel", {"rx": (0.05, 0.058), "ry": (0.035, 0.04), "rz": (0.03, 0.035)}, (950, 1050), (0.5, 0.7), ("orange", "yellow", "green", "red")),
    _k("toy football", "ellipsoid", "novel", {"rx": (0.055, 0.06), "ry": (0.033, 0.038)}, (100, 200), (0.8, 1.1), same=SPHEROID),
    # capsules (lying along x)
    _k("glue stick", "capsule", "hand", {"radius": (0.013, 0.015), "length": (0.08, 0.10)}, (700, 1000), (0.5, 0.8)),
    _k("flashlight", "capsule", "hand", {"radius": (0.014, 0.018), "length": (0.10, 0.12)}, (500, 900), (0.5, 0.8)),
    _k("cucumber", "capsule", "hand", {"radius": (0.016, 0.02), "length": (0.10, 0.12)}, (900, 1000), (0.6, 0.9), ("green", "yellow")),
    _k("carrot", "capsule", "hand", {"radius": (0.013, 0.016), "length": (0.09, 0.12)}, (950, 1050), (0.6, 0.9), ("orange", "yellow", "purple", "white")),
    _k("rolling pin", "capsule", "novel", {"radius": (0.015, 0.02), "length": (0.11, 0.12)}, (500, 700), (0.5, 0.8)),
    # tools (handle along x + head; lying flat)
    _k("screwdriver", "tool", "hand", {"handle_radius": (0.013, 0.015), "handle_length": (0.065, 0.08), "head_x": (0.03, 0.04), "head_y": (0.006, 0.008)}, (700, 1000), (0.5, 0.8), same={"head_z": "head_y"}, fixed={"head": "shaft"}),
    _k("hammer", "tool", "hand", {"handle_radius": (0.012, 0.014), "handle_length": (0.08, 0.09), "head_x": (0.02, 0.025), "head_y": (0.055, 0.07), "head_z": (0.02, 0.025)}, (600, 1000), (0.5, 0.8), fixed={"head": "box"}),
    _k("scrub brush", "tool", "hand", {"handle_radius": (0.012, 0.014), "handle_length": (0.05, 0.06), "head_x": (0.05, 0.06), "head_y": (0.04, 0.05), "head_z": (0.025, 0.035)}, (300, 500), (0.7, 1.0), fixed={"head": "box"}),
    _k("wooden spoon", "tool", "hand", {"handle_radius": (0.012, 0.013), "handle_length": (0.07, 0.08), "head_x": (0.04, 0.045), "head_y": (0.035, 0.045), "head_z": (0.015, 0.02)}, (600, 800), (0.5, 0.8), fixed={"head": "ellipsoid"}),
    _k("spatula", "tool", "novel", {"handle_radius": (0.012, 0.014), "handle_length": (0.06, 0.07), "head_x": (0.045, 0.055), "head_y": (0.04, 0.05), "head_z": (0.004, 0.006)}, (500, 900), (0.5, 0.8), fixed={"head": "box"}),
    _k("mallet", "tool", "novel", {"handle_radius": (0.012, 0.014), "handle_length": (0.07, 0.08), "head_x": (0.03, 0.035), "head_y": (0.06, 0.075), "head_z": (0.03, 0.035)}, (700, 1000), (0.8, 1.1), fixed={"head": "box"}),
    # curved (banana-like arcs of capsules, lying)
    _k("banana", "curved", "household", {"radius": (0.015, 0.017), "length": (0.075, 0.085), "bend": (0.015, 0.025)}, (900, 1000), (0.5, 0.8), ("yellow", "green", "brown")),
    _k("croissant", "curved", "novel", {"radius": (0.02, 0.024), "length": (0.07, 0.08), "bend": (0.025, 0.03)}, (150, 250), (0.7, 1.0), ("brown", "yellow")),
    # unseen-only families
    _k("toy dumbbell", "dumbbell", "novel", {"bar_radius": (0.008, 0.01), "bar_length": (0.06, 0.075), "end_radius": (0.016, 0.02)}, (900, 1300), (0.6, 0.9)),
    _k("chew bone", "dumbbell", "novel", {"bar_radius": (0.01, 0.012), "bar_length": (0.06, 0.07), "end_radius": (0.015, 0.018)}, (1000, 1200), (0.9, 1.2)),
    _k("thread spool", "spool", "novel", {"radius": (0.012, 0.015), "height": (0.04, 0.06), "flange_radius": (0.018, 0.022), "flange_height": (0.004, 0.006)}, (500, 800), (0.5, 0.8)),
    _k("yo-yo", "spool", "novel", {"radius": (0.005, 0.007), "height": (0.03, 0.035), "flange_radius": (0.026, 0.029), "flange_height": (0.012, 0.014)}, (600, 1000), (0.6, 0.9)),
)  # fmt: skip

KINDS_BY_NAME: dict[str, KindSpec] = {k.kind: k for k in KINDS}


# Plain primitives outside the catalog, with broad ranges: the base model's pretraining shapes (base_data).
PROCEDURAL_KINDS: tuple[KindSpec, ...] = (
    _k("block", "box", "procedural", {"x": (0.03, 0.10), "y": (0.03, 0.07), "z": (0.03, 0.11)}, (150, 900), (0.5, 0.9)),
    _k("cylinder", "cylinder", "procedural", {"radius": (0.016, 0.04), "height": (0.04, 0.12)}, (150, 900), (0.5, 0.9)),
    _k("ball", "sphere", "procedural", {"radius": (0.02, 0.04)}, (150, 700), (0.6, 1.0)),
    _k("capsule", "capsule", "procedural", {"radius": (0.015, 0.03), "length": (0.07, 0.14)}, (150, 900), (0.5, 0.9)),
    _k("egg", "ellipsoid", "procedural", {"rx": (0.02, 0.045), "ry": (0.018, 0.035), "rz": (0.018, 0.035)}, (150, 700), (0.6, 1.0)),
)

"""What an element asks the viewer to draw: glyphs in model coordinates (SI, x = spin axis).

An element returns them from :meth:`~windmill_fe.element.ElementBase.glyphs`; the viewer
(:mod:`windmill_fe.viz.geometry`) draws every glyph the same way whatever element declared it,
and knows no element type. Every glyph attached to a node moves with that node's displacement
(and, for rigid bodies, rotation); glyphs of an element with a ``spool`` turn with that spool.
``part`` is the kind/colour hint: one of 'shaft', 'structure', 'disc', 'blades', 'stator',
'bearing', 'support', 'mass' (see ``windmill_fe.viz.geometry.COLORS``).

Clearances are drawn magnified: with a render's gap magnification M, a glyph's ``clearance``
(or :class:`GapNodes`' per-node gaps, or a :class:`Patch`'s ``shift``) is drawn M times wider,
so that with displacements magnified by the same factor, touching in the picture is touching
in the model. Sizes left None are fitted by the viewer to what other glyphs draw at the node
(the rule is stated on each field).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

PARTS = ("shaft", "structure", "disc", "blades", "stator", "bearing", "support", "mass")


@dataclass(frozen=True)
class Tube:
    """A beam between two nodes: a circular (``radius``, ``inner_radius``; hollow when > 0) or
    rectangular (``width`` x ``height`` along the local y', z' axes) section swept along the
    cubic Hermite interpolant of the nodal motion. Part 'shaft' when the element spins, else
    'structure'; ``orientation`` the local y' reference (None: global y, or z along y)."""

    nodes: tuple[int, int]
    radius: float                      # [m] outer radius; for a rectangle: half the larger side
    inner_radius: float = 0.0          # [m]
    width: float | None = None         # [m] rectangular section (with height)
    height: float | None = None        # [m]
    orientation: Any = None

    @property
    def rectangular(self) -> bool:
        return self.width is not None


@dataclass(frozen=True)
class Disc:
    """A rigid body of revolution about x at ``node`` (outer/inner radius, axial width [m]),
    moving rigidly with the node; striped when it spins. ``outer_radius`` None: a disc of
    unknown size, drawn 4 shaft radii wide and one shaft radius thick."""

    node: int
    outer_radius: float | None
    inner_radius: float = 0.0
    width: float | None = None
    part: str = "disc"


@dataclass(frozen=True)
class Spring:
    """A spring symbol: on one node a pedestal to ground (radially outward, sized by the
    section drawn there), between two nodes a line moving with both."""

    nodes: tuple[int, ...]
    part: str = "bearing"


@dataclass(frozen=True)
class Support:
    """Fixed blocks on the supported directions ('uy', 'uz') of ``node``, outside the largest
    disc (or section) drawn."""

    node: int
    directions: tuple[str, ...] = ("uy", "uz")
    part: str = "support"


@dataclass(frozen=True)
class Mass:
    """A box at ``node`` (moving rigidly with it), 0.8 section radii in half size."""

    node: int
    part: str = "mass"


@dataclass(frozen=True)
class ContactRing:
    """A stator ring around ``rotor_node`` at radial ``clearance`` [m] (drawn magnified):
    about the stator node (or the rotor node's axis when None), its centre offset by
    ``stator_offset`` (y, z) [m]. ``rotor_radius`` None: the radius of the disc drawn at the
    rotor node, else of its section, else five clearances; a rotor ring is drawn too where
    nothing else draws the rotor. Contact markers sit on the ring at the element's angles."""

    rotor_node: int
    clearance: float
    stator_node: int | None = None
    stator_offset: tuple[float, float] = (0.0, 0.0)
    rotor_radius: float | None = None
    part: str = "stator"


@dataclass(frozen=True)
class Blades:
    """Thin radial plates on ``node`` (turning with it) at ``angles`` [rad] from
    ``hub_radius`` to ``tip_radii`` [m]; the chord is the width of the disc drawn at the node
    or 0.3 mean blade lengths, the larger. ``clearance`` [m]: tip gap (largest tip to the
    casing). ``casing``: (centre (y, z), radius) of a rigid casing ring to draw, or None.
    Contact markers sit at the blade tips."""

    node: int
    angles: Any
    hub_radius: float
    tip_radii: Any
    clearance: float
    casing: tuple | None = None
    index: Any = None                  # blade numbers (default 0, 1, ...), for labels
    part: str = "blades"


@dataclass(frozen=True)
class NodeBand:
    """A band through ring ``nodes`` (one translating section per node, a quad between
    neighbours, closed), unless a :class:`Tube` already draws one of them."""

    nodes: tuple[int, ...]
    part: str = "stator"


@dataclass(frozen=True)
class GapNodes:
    """Nodes standing a ``gap`` [m] (per node) away from a contact surface along the unit
    ``directions`` (n, 3): drawn at M times that gap (their drawn position moves by
    (M − 1) gap direction), so every glyph through them is drawn with the magnified gap."""

    nodes: tuple[int, ...]
    directions: Any
    gaps: Any


@dataclass(frozen=True)
class NodeRingContact:
    """Contact points on the ring through ``nodes`` (rotor side, radius ``rotor_radius``,
    ``clearance`` [m]): markers at the element's contact angles on that ring."""

    nodes: tuple[int, ...]
    rotor_radius: float
    clearance: float


@dataclass(frozen=True)
class Patch:
    """A flat polygon through ``points`` (k, 3) [m] in model coordinates, fixed, or
    translating with ``node``; ``shift`` (3,) [m]: the clearance vector it stands off the
    contact by, drawn magnified (the polygon moves by (M − 1) shift). ``standoff``: a node
    whose drawn body the polygon faces (a stop against a disc rim): it is drawn further out
    along ``shift`` by that body's radius (the disc's, else the tube section's)."""

    points: Any
    node: int | None = None
    shift: Any = None
    standoff: int | None = None
    part: str = "stator"


@dataclass
class ContactMarkers:
    """Where an element's contact points are and how hard they push, for renders:
    ``force`` (n_c, n_t) or (n_t,) [N] (normal force per contact point), ``angle`` the
    points' angles [rad] about the contact glyph's axis ((n_c,) fixed, (n_t,) or (n_c, n_t)),
    or None when the points are the element's nodes."""

    force: np.ndarray
    angle: np.ndarray | None = None


__all__ = ["PARTS", "Tube", "Disc", "Spring", "Support", "Mass", "ContactRing", "Blades",
           "NodeBand", "GapNodes", "NodeRingContact", "Patch", "ContactMarkers"]

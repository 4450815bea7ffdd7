"""The training envelope: the range of the training objects' quantities, and what of an object lies
outside it (mass kg, per-pad load N, mu, E Pa, shape, curvature 1/m)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from .grasp import G
from .graspobject import GraspObject
from .registry import objects_in

#: The quantities :meth:`Envelope.outside` compares, in this order.
QUANTITIES = ("mass", "load", "mu", "E", "shape", "curvature")

#: Relative slack of the envelope's comparisons: a value counts as inside when it exceeds the
#: training range by less than this fraction (so a training object is never outside its own
#: envelope through rounding, e.g. after ``replace`` with a recomputed number).
ENVELOPE_RTOL = 1e-9


def per_pad_load(obj: GraspObject) -> float:
    """The load one pad carries once ``obj`` hangs free: ``m g / 2`` (N)."""
    return obj.mass * G / 2.0


def contact_curvature(obj: GraspObject) -> float:
    """Curvature (1/m) of the grasped surface: ``1 / curvature_radius`` for a sphere or cylinder, 0 for
    a block (the sensor model treats every block face as flat)."""
    return 0.0 if obj.shape == "block" else 1.0 / obj.curvature_radius


#: (unit label, scale from SI to that unit) for printing each numeric quantity.
_SHOW = {"mass": ("kg", 1.0), "load": ("N", 1.0), "mu": ("", 1.0), "E": ("MPa", 1e-6),
         "curvature": ("1/m", 1.0)}


def _value(obj: GraspObject, name: str) -> float:
    if name == "load":
        return per_pad_load(obj)
    if name == "curvature":
        return contact_curvature(obj)
    return float(getattr(obj, name))


def _show(name: str, x: float, digits: int) -> str:
    """``x`` (SI) in the display unit of ``name`` (E in MPa below 1 GPa, in GPa above)."""
    unit, scale = ("GPa", 1e-9) if name == "E" and x >= 1e9 else _SHOW[name]
    return f"{x * scale:.{digits}g}" + (f" {unit}" if unit else "")


def _pair(name: str, x: float, ref: float) -> tuple[str, str]:
    """Both numbers with enough significant digits (3 at least) to tell them apart."""
    for digits in range(3, 10):
        a, b = _show(name, x, digits), _show(name, ref, digits)
        if a != b:
            break
    return a, b


@dataclass(frozen=True)
class Envelope:
    """The range ``(min, max)`` of the training objects' quantities (built by :func:`envelope`), SI units.

    ``object_ids``; ``mass`` kg; ``load`` N, the per-pad load ``m g / 2``; ``mu``; ``E`` Pa; ``shapes``
    (sorted); ``curvature``: ``(shape, min, max)`` per training shape, 1/m (:func:`contact_curvature`).
    Curvature is compared within an object's own shape (a sphere's point contact and a cylinder's line
    contact are not one scale); an object of a shape no training object has is reported as ``"shape"``.
    """

    object_ids: tuple[int, ...]
    mass: tuple[float, float]
    load: tuple[float, float]
    mu: tuple[float, float]
    E: tuple[float, float]
    shapes: tuple[str, ...]
    curvature: tuple[tuple[str, float, float], ...]

    def range(self, name: str, shape: str | None = None) -> tuple[float, float] | None:
        """``(min, max)`` of a numeric quantity (``"curvature"`` needs the ``shape``; None when no
        training object has it)."""
        if name == "curvature":
            for s, lo, hi in self.curvature:
                if s == shape:
                    return lo, hi
            return None
        if name not in ("mass", "load", "mu", "E"):
            raise ValueError(f"name must be one of ('mass', 'load', 'mu', 'E', 'curvature'), got {name!r}")
        return getattr(self, name)

    def _check(self, obj) -> GraspObject:
        if not isinstance(obj, GraspObject):
            raise TypeError(f"obj must be a GraspObject (see objects.get_object), got {type(obj).__name__}")
        return obj

    def deviations(self, obj: GraspObject) -> list[tuple[str, str]]:
        """``[(name, how), ...]`` for each quantity of ``obj`` outside the envelope, in the order of
        :data:`QUANTITIES`; ``how`` says by how much, e.g. ``"load 2.06 N > max 1.96 N (+5 %)"``."""
        obj = self._check(obj)
        out = []
        for name in QUANTITIES:
            if name == "shape":
                if obj.shape not in self.shapes:
                    out.append((name, f"shape {obj.shape} not among the training shapes "
                                      f"({', '.join(self.shapes)})"))
                continue
            rng = self.range(name, obj.shape)
            if rng is None:     # curvature of a shape no training object has: reported as "shape"
                continue
            lo, hi = rng
            x = _value(obj, name)
            label = name if name != "curvature" else f"curvature ({obj.shape}s)"
            if x < lo - ENVELOPE_RTOL * abs(lo):
                a, b = _pair(name, x, lo)
                rel = f" ({(x - lo) / lo:+.0%})" if lo > 0 else ""
                out.append((name, f"{label} {a} < min {b}{rel}"))
            elif x > hi + ENVELOPE_RTOL * abs(hi):
                a, b = _pair(name, x, hi)
                rel = f" ({(x - hi) / hi:+.0%})" if hi > 0 else ""
                out.append((name, f"{label} {a} > max {b}{rel}"))
        return out

    def outside(self, obj: GraspObject) -> list[str]:
        """The names (from :data:`QUANTITIES`, in that order) of ``obj``'s quantities outside the
        training range; ``[]`` for an object inside the envelope (every training object is)."""
        return [name for name, _ in self.deviations(obj)]

    def describe(self, obj: GraspObject) -> str:
        """One line: ``"object 10 (name): load 2.06 N > max 1.96 N (+5 %); ..."`` or ``"...: inside the
        training envelope"``."""
        dev = self.deviations(obj)
        what = "; ".join(how for _, how in dev) if dev else "inside the training envelope"
        return f"object {obj.id} ({obj.name}): {what}"

    def table(self, objects, columns: Mapping[str, Mapping[int, Any]] | None = None) -> str:
        """A markdown table, one row per object: id, name, any extra ``columns`` (``{title: {object
        id: cell}}``, e.g. ``{"success": {8: "90 %"}}``; a missing id is "–"), the quantities outside
        the training envelope (``"load, mu"`` or ``"–"``) and by how much."""
        objs = [self._check(o) for o in _object_list(objects, "objects")]
        columns = dict(columns or {})
        head = ("| object | name | " + "".join(f"{t} | " for t in columns)
                + "outside the training envelope | by how much |\n|---|---|"
                + "---|" * len(columns) + "---|---|\n")
        rows = []
        for o in objs:
            dev = self.deviations(o)
            extra = "".join(f"{col.get(o.id, '–')} | " for col in columns.values())
            rows.append(f"| {o.id} | {o.name} | {extra}{', '.join(n for n, _ in dev) or '–'} | "
                        f"{'; '.join(h for _, h in dev) or '–'} |\n")
        return head + "".join(rows)

    def summary(self) -> str:
        """The ranges, one line each."""
        def span(name, lo, hi):
            a, b = _pair(name, lo, hi)
            return f"{a} .. {b}" if lo != hi else a
        lines = [f"training envelope of objects {list(self.object_ids)}:"]
        lines += [f"  {n:9s} {span(n, *getattr(self, n))}" for n in ("mass", "load", "mu", "E")]
        lines.append(f"  {'shape':9s} {', '.join(self.shapes)}")
        lines += [f"  {'curvature':9s} {s}: {span('curvature', lo, hi)}" for s, lo, hi in self.curvature]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.summary()


def _object_list(objects, name: str) -> list:
    """A split name's objects, or the items of an iterable (a single GraspObject is a list of one)."""
    if isinstance(objects, str):
        return list(objects_in(objects))
    if isinstance(objects, GraspObject):
        return [objects]
    try:
        return list(objects)
    except TypeError:
        raise TypeError(f"{name} must be a split name or an iterable of GraspObjects, got "
                        f"{type(objects).__name__}") from None


def envelope(training_objects) -> Envelope:
    """The training envelope of ``training_objects`` (GraspObjects or a split name): the range of each
    quantity of :data:`QUANTITIES` over them.

    >>> from gentlegrasp_min.objects import get_object
    >>> env = envelope(objects_in("train"))
    >>> env.outside(get_object(3)), env.outside(get_object(3).replace(mu=0.3, mass=2.0))
    ([], ['mass', 'load', 'mu'])

    ``ValueError`` for an empty set, ``TypeError`` naming the position of an item that is not a
    :class:`GraspObject`.
    """
    objs = _object_list(training_objects, "training_objects")
    if not objs:
        raise ValueError("training_objects must hold at least one GraspObject, got none")
    for k, o in enumerate(objs):
        if not isinstance(o, GraspObject):
            raise TypeError(f"training_objects[{k}] must be a GraspObject (use objects.get_object(id) "
                            f"or objects_in('train')), got {type(o).__name__}")

    def span(values):
        values = list(values)
        return (min(values), max(values))

    shapes = tuple(sorted({o.shape for o in objs}))
    return Envelope(
        object_ids=tuple(o.id for o in objs),
        mass=span(o.mass for o in objs),
        load=span(per_pad_load(o) for o in objs),
        mu=span(o.mu for o in objs),
        E=span(o.E for o in objs),
        shapes=shapes,
        curvature=tuple((s, *span(contact_curvature(o) for o in objs if o.shape == s)) for s in shapes),
    )

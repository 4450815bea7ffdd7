"""The object catalog: the paper's 14 household objects (Fig. 6) plus its two out-of-distribution ones.

The data live in ``data/objects.json`` (one entry per object, with a header saying what each field
means).  **The numbers are our assumptions, not the paper's**: the paper shows photographs and measured
friction coefficients (Fig. 6c) but no table of masses, sizes or stiffnesses, so we chose plausible
household objects whose friction spreads over about 0.4-1.3 and whose minimum grasp force
``F_min = m g / (2 mu)`` lands in about 0.5-5 N.

Numbering follows Fig. 6: ids 1-7 train and test the model (``split="train"``), 8-12 are the unseen
objects of the online evaluation (``"online"``), 13-14 those of the comparison experiments
(``"comparison"``).  Ids **15** (frozen orange, mu about 0.3) and **16** (plush toy, softer than the
gel) are the out-of-distribution objects of the paper's conclusion (``"ood"``); integer ids keep every
array of object ids numeric.

>>> from gentlegrasp_min.objects import get_object, objects_in
>>> can = get_object(2)
>>> can.name, can.shape, round(can.minimum_grasp_force, 2)
('soda can', 'cylinder', 3.53)
>>> [o.id for o in objects_in("online")]
[8, 9, 10, 11, 12]

The loader validates every entry (unique ids 1..16, known shape and split, positive mass, size and E,
``0 < mu``, ``0 <= nu < 0.5``, finite numbers, a centre of mass inside the body) and raises a
``ValueError`` naming the object and the field.  Used by the simulator (``gentlegrasp_min.sim``) and
the demonstrations; taught in notebook 04.

**Your own objects.**  A :class:`GraspObject` you build (a new id, any split name or none, or a
catalog object changed with ``obj.replace(...)``) is accepted wherever an object is
(``run_episode``, ``measure_friction``, ``generate_demos``, ``evaluate_controller``,
``check_controller``), and it is *that* object which runs: objects travel to worker processes by
value, never looked up again by id.  To make new objects known by id as well (``get_object``,
``objects_in``, the CLI's ``--objects``), add them to the catalog with :func:`register` (objects or a
catalog file of the same format, whose objects are *added* to the shipped ones):

>>> from gentlegrasp_min.objects import register, unregister
>>> jar = register(get_object(12).replace(id=101, name="heavy jar", mass=0.6, mu=0.35, split="mine"))[0]
>>> get_object(101) is jar, [o.id for o in objects_in("mine")]
(True, [101])
>>> unregister(101).name
'heavy jar'

**The training envelope.**  :func:`envelope` gives the range of the training objects' quantities,
and ``envelope(train).outside(obj)`` names those of ``obj`` outside it (``"mass"``, ``"load"`` = the
per-pad load m g / 2, ``"mu"``, ``"E"``, ``"shape"``, ``"curvature"`` = 1 / curvature_radius,
compared within the object's shape); ``describe``/``table`` say by how much.  Notebook 07 and
``reproduce`` print it next to each evaluated object's success.

**Virtual training objects.**  :func:`sample_objects` draws any number of new objects (ids from
1000) from documented ranges of household objects (the ``VIRTUAL_*`` constants, each citing a
source or labelled as our assumption, set without looking at the evaluation objects 8-16).
"""

from __future__ import annotations

import functools
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from .. import DATA_DIR
from .. import _checks
from .grasp import minimum_grasp_force as _minimum_grasp_force

#: The shapes the simulator knows: a box, an upright cylinder (a box in the 2D world), a sphere.
SHAPES = ("block", "cylinder", "sphere")

#: The splits of Fig. 6 plus the out-of-distribution pair, with the ids each must hold.
SPLITS = {
    "train": tuple(range(1, 8)),
    "online": tuple(range(8, 13)),
    "comparison": (13, 14),
    "ood": (15, 16),
}

#: Number of entries of ``size`` per shape.
SIZE_LENGTHS = {"block": 3, "cylinder": 2, "sphere": 1}

#: The catalog file shipped with the repository.
DEFAULT_PATH = DATA_DIR / "objects.json"

#: Environment variable that points the loader to another catalog file.
PATH_ENV = "GENTLEGRASP_OBJECTS"

_FORMAT = "gentlegrasp_min.objects"


@dataclass(frozen=True)
class GraspObject:
    """One catalog object (SI units).  Build it through :func:`catalog`/:func:`get_object`.

    Attributes
    ----------
    id : int
        Number as in the paper's Fig. 6 (1-14), 15-16 for the out-of-distribution pair.
    name, notes : str
    shape : ``"block" | "cylinder" | "sphere"``
        A cylinder stands upright and is grasped on its curved side.
    mass : float
        kg, including added metal pieces.
    mu : float
        Pad-object Coulomb friction coefficient: the truth the simulator uses.
    size : tuple of float
        m; block ``(width, height, depth)`` with the width along the grasp axis; cylinder
        ``(radius, length)``; sphere ``(radius,)``.
    curvature_radius : float
        m, radius of curvature of the grasped surface for Hertz contact (sphere/cylinder radius; a
        large value stands for a block's flat face).
    E, nu : float
        Effective Young's modulus (Pa) and Poisson's ratio of the object's surface.
    roughness : float
        m, arithmetic mean roughness Ra of the grasped surface.
    com_offset : tuple of float
        m, ``(x, y)`` of the centre of mass from the geometric centre in the object frame (x along the
        grasp axis toward the right pad, y up).  A sideways offset makes a grasp pivot.
    split : str or None
        The catalog's ``"train" | "online" | "comparison" | "ood"``; a user object may carry any
        non-empty name (``objects_in`` finds it once :func:`register`-ed) or None.
    """

    id: int
    name: str
    shape: str
    mass: float
    mu: float
    size: tuple[float, ...]
    curvature_radius: float
    E: float
    nu: float
    roughness: float
    com_offset: tuple[float, float]
    split: str | None = None
    notes: str = ""

    def __post_init__(self):
        _validate(self)

    @property
    def minimum_grasp_force(self) -> float:
        """``F_min = m g / (2 mu)`` in N (:func:`gentlegrasp_min.objects.grasp.minimum_grasp_force`)."""
        return _minimum_grasp_force(self.mass, self.mu)

    @property
    def width(self) -> float:
        """Extent along the grasp axis (m): block width, 2 x radius otherwise."""
        return self.size[0] if self.shape == "block" else 2.0 * self.size[0]

    @property
    def height(self) -> float:
        """Vertical extent standing on the ground (m): block height, cylinder length, sphere diameter."""
        if self.shape == "block":
            return self.size[1]
        return self.size[1] if self.shape == "cylinder" else 2.0 * self.size[0]

    @property
    def depth(self) -> float:
        """Extent out of the 2D plane (m): block depth, 2 x radius otherwise."""
        return self.size[2] if self.shape == "block" else 2.0 * self.size[0]

    def replace(self, **changes) -> "GraspObject":
        """A validated copy with some fields changed, e.g. ``obj.replace(com_offset=(0.0, 0.0))``."""
        from dataclasses import replace as _replace

        return _replace(self, **changes)


def _validate(obj: GraspObject) -> None:
    """Check one object; messages name the object and the field.  Normalises types in place."""
    label = f"object {obj.id!r}" + (f" ({obj.name})" if isinstance(obj.name, str) and obj.name else "")
    set_ = functools.partial(object.__setattr__, obj)

    def wrap(field: str, check, *args):
        try:
            return check(f"{label}: {field}", *args)
        except (TypeError, ValueError) as exc:
            raise ValueError(str(exc)) from None

    set_("id", wrap("id", _checks.integer, obj.id, 1))
    if not isinstance(obj.name, str) or not obj.name.strip():
        raise ValueError(f"{label}: name must be a non-empty string, got {obj.name!r}")
    if not isinstance(obj.notes, str):
        raise ValueError(f"{label}: notes must be a string, got {type(obj.notes).__name__}")
    if obj.shape not in SHAPES:
        raise ValueError(f"{label}: shape must be one of {SHAPES}, got {obj.shape!r}")
    if obj.split is not None and (not isinstance(obj.split, str) or not obj.split.strip()):
        raise ValueError(f"{label}: split must be a non-empty string (the catalog's are "
                         f"{tuple(SPLITS)}) or None, got {obj.split!r}")
    set_("mass", wrap("mass", _checks.positive, obj.mass))
    set_("mu", wrap("mu", _checks.positive, obj.mu))
    set_("E", wrap("E", _checks.positive, obj.E))
    set_("nu", wrap("nu", lambda n, v: _checks.in_range(n, v, 0.0, 0.5, hi_open=True), obj.nu))
    set_("roughness", wrap("roughness", _checks.non_negative, obj.roughness))
    set_("curvature_radius", wrap("curvature_radius", _checks.positive, obj.curvature_radius))
    size = _vector(label, "size", obj.size, SIZE_LENGTHS[obj.shape], positive=True)
    set_("size", size)
    com = _vector(label, "com_offset", obj.com_offset, 2)
    set_("com_offset", com)
    if obj.shape in ("sphere", "cylinder") and not math.isclose(obj.curvature_radius, size[0],
                                                               rel_tol=1e-9):
        raise ValueError(f"{label}: curvature_radius must equal the {obj.shape}'s radius "
                         f"{size[0]} m, got {obj.curvature_radius}")
    if obj.shape == "sphere":
        inside = math.hypot(*com) < size[0]
    else:
        w, h = (size[0], size[1]) if obj.shape == "block" else (2 * size[0], size[1])
        inside = abs(com[0]) < w / 2 and abs(com[1]) < h / 2
    if not inside:
        raise ValueError(f"{label}: com_offset {com} m must lie inside the {obj.shape} of size {size} m")


def _vector(label: str, field: str, value: Any, n: int, positive: bool = False) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != n:
        raise ValueError(f"{label}: {field} must be a list of {n} numbers, got {value!r}")
    check = _checks.positive if positive else _checks.real
    out = []
    for i, v in enumerate(value):
        try:
            out.append(check(f"{label}: {field}[{i}]", v))
        except (TypeError, ValueError) as exc:
            raise ValueError(str(exc)) from None
    return tuple(out)


_FIELDS = ("id", "name", "shape", "mass", "mu", "size", "curvature_radius", "E", "nu", "roughness",
           "com_offset", "split")


def _read_objects(path: str | os.PathLike) -> list[GraspObject]:
    """The validated objects of one catalog file (format, fields, values, unique ids)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileNotFoundError(f"object catalog not found: {path}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"object catalog {path} is not valid JSON: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != _FORMAT or not isinstance(doc.get("objects"), list):
        raise ValueError(f"object catalog {path} must be a JSON object with format {_FORMAT!r} and "
                         "an 'objects' list")
    objects = []
    for k, entry in enumerate(doc["objects"]):
        if not isinstance(entry, dict):
            raise ValueError(f"object entry #{k} in {path} must be a JSON object")
        label = f"object {entry.get('id', f'entry #{k}')!r}"
        missing = [f for f in _FIELDS if f not in entry]
        unknown = sorted(set(entry) - set(_FIELDS) - {"notes"})
        if missing:
            raise ValueError(f"{label}: missing field(s) {missing} in {path}")
        if unknown:
            raise ValueError(f"{label}: unknown field(s) {unknown} in {path}")
        objects.append(GraspObject(**entry))
    ids = [o.id for o in objects]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ValueError(f"object catalog {path}: duplicate id(s) {dup}")
    return objects


def load_catalog(path: str | os.PathLike | None = None) -> tuple[GraspObject, ...]:
    """Read and validate a catalog file (default ``data/objects.json``, or ``$GENTLEGRASP_OBJECTS``).

    Returns the objects sorted by id.  Raises ``ValueError`` naming the object and the field for a
    malformed entry, a missing or unknown field, a duplicate id, or a split that does not hold exactly
    its ids (train 1-7, online 8-12, comparison 13-14, ood 15-16).  Such a file *replaces* the shipped
    catalog; to *add* objects to it use :func:`register`.
    """
    if path is None:
        path = os.environ.get(PATH_ENV) or DEFAULT_PATH
    objects = _read_objects(path)
    for split, want in SPLITS.items():
        got = tuple(sorted(o.id for o in objects if o.split == split))
        if got != want:
            raise ValueError(f"object catalog {path}: split {split!r} must hold ids {list(want)}, "
                             f"got {list(got)}")
    return tuple(sorted(objects, key=lambda o: o.id))


@functools.lru_cache(maxsize=None)
def _cached(path: str) -> tuple[GraspObject, ...]:
    return load_catalog(path)


#: objects added by register(), by id (in this process; workers get objects by value)
_REGISTERED: dict[int, GraspObject] = {}


def _shipped() -> tuple[GraspObject, ...]:
    return _cached(str(os.environ.get(PATH_ENV) or DEFAULT_PATH))


def catalog() -> tuple[GraspObject, ...]:
    """All objects, sorted by id: the shipped ones (ids 1-16, loaded once and cached) plus those
    added with :func:`register`."""
    shipped = _shipped()
    if not _REGISTERED:
        return shipped
    return tuple(sorted(shipped + tuple(_REGISTERED.values()), key=lambda o: o.id))


def register(*items: "GraspObject | str | os.PathLike") -> tuple[GraspObject, ...]:
    """Add objects to the catalog (in this process): GraspObject instances and/or paths of catalog
    files in the shipped format (``data/objects.json``'s ``format`` and fields; any ids and split
    names, every entry validated).  Returns the added objects.

    Afterwards ``get_object(id)``, ``objects_in(split)`` and ``catalog()`` know them.  An id already in
    the catalog is a ``ValueError`` naming both objects (registering the *same* object again is a
    no-op, so a notebook cell may be re-run); remove an added object with :func:`unregister`.  A
    malformed entry raises ``ValueError`` naming the object and the field (as the loader does), a
    non-object a ``TypeError``.  Passing an object directly to ``run_episode``, ``evaluate_controller``
    etc. needs no registration: registration is for finding it by id or split.
    """
    new: list[GraspObject] = []
    for item in items:
        if isinstance(item, GraspObject):
            new.append(item)
        elif isinstance(item, (str, os.PathLike)):
            new.extend(_read_objects(item))
        else:
            raise TypeError(f"register: expected GraspObjects or catalog file paths, got "
                            f"{type(item).__name__}")
    known = {o.id: o for o in catalog()}
    seen: dict[int, GraspObject] = {}
    for obj in new:
        other = seen.get(obj.id, known.get(obj.id))
        if other is not None and other != obj:
            where = "registered" if obj.id in _REGISTERED or obj.id in seen else "shipped"
            raise ValueError(f"register: object id {obj.id} ({obj.name}) is already in the catalog as "
                             f"{other.name!r} ({where}); give the new object an unused id (the shipped "
                             f"ones are {list(o.id for o in _shipped())}), or unregister({obj.id}) first")
        seen[obj.id] = obj
    _REGISTERED.update({k: v for k, v in seen.items() if k not in known})
    return tuple(known.get(o.id, o) for o in new)


def unregister(id: int) -> GraspObject:
    """Remove an object added with :func:`register`; returns it.  ``ValueError`` for a shipped or
    unknown id."""
    id = _checks.integer("id", id)
    if id not in _REGISTERED:
        shipped = any(o.id == id for o in _shipped())
        raise ValueError(f"unregister: object {id} is {'a shipped one' if shipped else 'not registered'}; "
                         f"registered ids are {sorted(_REGISTERED)}")
    return _REGISTERED.pop(id)


def object_ids() -> tuple[int, ...]:
    """The known ids, sorted."""
    return tuple(o.id for o in catalog())


def get_object(id: int) -> GraspObject:
    """The object with this id (1-14 as in Fig. 6, 15 frozen orange, 16 plush toy, or one added with
    :func:`register`).

    ``TypeError`` for a non-integer id, ``ValueError`` naming the known ids for an unknown one.
    """
    id = _checks.integer("id", id)
    for obj in catalog():
        if obj.id == id:
            return obj
    raise ValueError(f"unknown object id {id}; known ids are {list(object_ids())} (add your own "
                     f"with gentlegrasp_min.objects.register, or pass the GraspObject itself)")


def splits() -> tuple[str, ...]:
    """The split names of the catalog: the shipped four, then those of registered objects."""
    extra = sorted({o.split for o in _REGISTERED.values() if o.split is not None} - set(SPLITS))
    return tuple(SPLITS) + tuple(extra)


def objects_in(split: str) -> tuple[GraspObject, ...]:
    """The objects of one split: ``"train"`` (1-7), ``"online"`` (8-12), ``"comparison"`` (13-14),
    ``"ood"`` (15-16), or a split name of registered objects."""
    known = splits()
    if split not in known:
        raise ValueError(f"split must be one of {known}, got {split!r}")
    return tuple(o for o in catalog() if o.split == split)


# ----------------------------------------------------------------------------------------------
# The training envelope


#: The quantities :meth:`Envelope.outside` compares, in this order.
QUANTITIES = ("mass", "load", "mu", "E", "shape", "curvature")

#: Relative slack of the envelope's comparisons: a value counts as inside when it exceeds the
#: training range by less than this fraction (so a training object is never outside its own
#: envelope through rounding, e.g. after ``replace`` with a recomputed number).
ENVELOPE_RTOL = 1e-9


def per_pad_load(obj: GraspObject) -> float:
    """The load one pad carries once ``obj`` hangs free: ``m g / 2`` (N)."""
    from .grasp import G

    return obj.mass * G / 2.0


def contact_curvature(obj: GraspObject) -> float:
    """Curvature (1/m) of the grasped surface: ``1 / curvature_radius`` for a sphere or cylinder,
    **0 for a block**: the sensor model treats every block face as flat (its ``curvature_radius`` is
    a nominal large value that no law uses)."""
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
    """The range of the training objects' quantities (built by :func:`envelope`).

    Attributes (SI units; each range is ``(min, max)`` over the training objects)
    ----------
    object_ids : tuple of int
        The training objects' ids, in the order given.
    mass : kg.   load : N, the per-pad load ``m g / 2``.   mu : friction coefficient.   E : Pa.
    shapes : tuple of str
        The training objects' shapes (sorted).
    curvature : tuple of ``(shape, min, max)``
        Contact curvature (1/m, :func:`contact_curvature`) per training shape: an object is compared
        with the training objects **of its own shape** (a sphere's point contact and a cylinder's line
        contact make different tactile images, so their radii are not one scale), and a block face
        counts as flat (0).  An object of a shape no training object has is reported as ``"shape"``
        alone: there is no same-shape curvature to compare it with.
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
        """One line: ``"object 10 (name): load 2.06 N > max 1.96 N (+5 %); ..."`` or ``"...: inside
        the training envelope"``."""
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
    """The training envelope of ``training_objects`` (GraspObjects, or a split name such as
    ``"train"``): the range of each quantity of :data:`QUANTITIES` over them.

    >>> env = envelope(objects_in("train"))
    >>> env.outside(get_object(3)), env.outside(get_object(3).replace(mu=0.3, mass=2.0))
    ([], ['mass', 'load', 'mu'])

    ``ValueError`` for an empty set, ``TypeError`` naming the position of an item that is not a
    :class:`GraspObject` (use :func:`get_object` for ids).  See :class:`Envelope` for ``outside``,
    ``deviations``, ``describe``, ``table`` and how curvature is compared (within a shape).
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


# ----------------------------------------------------------------------------------------------
# Virtual training objects
#
# The ranges below were set WITHOUT looking at the evaluation objects 8-16 of the catalog (neither
# their entries in data/objects.json nor any number derived from them): they come from the sources
# named next to each range, from the simulator's own limits, or are labelled as our assumption.

#: Mass, kg, log-uniform.  Informed by the Yale-CMU-Berkeley (YCB) object set (B. Calli et al.,
#: "Benchmarking in Manipulation Research Using the Yale-CMU-Berkeley Object and Model Set", IEEE
#: Robotics & Automation Magazine 22(3):36-52, 2015), whose food and kitchen items held in one hand
#: weigh from tens of grams to about a kilogram; the bounds 0.03-0.6 kg are OUR ASSUMPTION, cut to
#: what a two-finger parallel gripper lifts by friction alone.
VIRTUAL_MASS = (0.03, 0.6)

#: Pad-object friction coefficient, uniform.  ASSUMPTION: a silicone gel pad on dry household
#: surfaces (smooth plastic or glass at the low end, rubber at the high end); no single published
#: table covers the gel against household materials.
VIRTUAL_MU = (0.3, 1.3)

#: Minimum grasp force ``m g / (2 mu)``, N: a draw outside is redrawn.  ASSUMPTION, from the
#: simulator's limits: below 0.2 N the 0.4 N preload alone holds the object twice over (nothing to
#: learn); above 5 N the demonstration law's commands (up to 2 F_min = 10 N) lie far beyond the grips
#: at which the contact measures are valid (up to 4 N on a flat face, ``gentlegrasp_min.study.validity``)
#: and approach the gripper's 20 N saturation.
VIRTUAL_MIN_GRASP_FORCE = (0.2, 5.0)

#: Bulk density (kg/m^3) mass / volume of the shape: a draw outside is redrawn.  ASSUMPTION: from a
#: packaged dry good (about 100) to a solid object or a metal-weighted one (2000).
VIRTUAL_DENSITY = (100.0, 2000.0)

#: Probability of each shape.  ASSUMPTION: equal thirds.
VIRTUAL_SHAPES = {"block": 1 / 3, "cylinder": 1 / 3, "sphere": 1 / 3}

#: Sizes (m), uniform, per shape in the order of ``GraspObject.size``.  ASSUMPTION, informed by the
#: YCB set's boxes, cans, bottles and balls (Calli et al. 2015): the width along the grasp axis stays
#: within a parallel gripper's opening (at most 90 mm).
VIRTUAL_SIZE = {
    "block": ((0.03, 0.09), (0.04, 0.20), (0.03, 0.12)),   # width (grasp axis), height, depth
    "cylinder": ((0.015, 0.045), (0.05, 0.20)),            # radius, length (standing upright)
    "sphere": ((0.02, 0.05),),                             # radius: golf ball to softball
}

#: A block's nominal ``curvature_radius`` (m), log-uniform: the catalog's convention for a flat face
#: (>= 0.5 m, ``data/objects.json``'s ``units``); the sensor model treats every block face as flat.
VIRTUAL_BLOCK_CURVATURE_RADIUS = (0.5, 5.0)

#: Centre-of-mass offset as a fraction of the half-extent, uniform in +-(x, y): block/cylinder
#: (along the grasp axis, up); sphere both relative to its radius.  ASSUMPTION (a handle, settled
#: liquid or a weight inside; the sphere's offset stays well inside it).
VIRTUAL_COM_FRACTION = {"block": (0.2, 0.3), "cylinder": (0.2, 0.3), "sphere": (0.2, 0.2)}

#: Surface materials, drawn with equal probability: Young's modulus E (Pa, log-uniform), Poisson's
#: ratio nu (uniform) and roughness Ra (m, log-uniform).  E and nu: the material-class ranges of
#: M. F. Ashby, "Materials Selection in Mechanical Design", 4th ed., Butterworth-Heinemann 2011
#: (property charts and data tables; rounded), except paperboard, whose value is the effective
#: contact modulus of a box face that yields under a finger, OUR ASSUMPTION.  Ra: ASSUMPTION, the
#: order of magnitude of each finish (glazed/polished 10-300 nm, moulded or drawn 0.1-2 um, paper and
#: wood a few um).
VIRTUAL_MATERIALS = {
    "paperboard": {"E": (1e7, 1e8), "nu": (0.25, 0.35), "roughness": (1e-6, 6e-6)},
    "wood": {"E": (1e9, 2e10), "nu": (0.3, 0.4), "roughness": (2e-6, 1e-5)},
    "polymer": {"E": (2e8, 4e9), "nu": (0.35, 0.46), "roughness": (1e-7, 2e-6)},
    "glass or ceramic": {"E": (5e10, 1e11), "nu": (0.2, 0.26), "roughness": (1e-8, 3e-7)},
    "metal": {"E": (6.8e10, 2.1e11), "nu": (0.27, 0.34), "roughness": (1e-7, 1e-6)},
    "rubber": {"E": (1e6, 1e8), "nu": (0.45, 0.49), "roughness": (1e-6, 1e-5)},
}

#: The first id of :func:`sample_objects` (the shipped catalog uses 1-16).
VIRTUAL_FIRST_ID = 1000

_VIRTUAL_STREAM = 0x6A5C1E  # a fixed key that keeps these draws apart from the package's other seeds
_MAX_REDRAWS = 10_000


def _volume(shape: str, size: tuple[float, ...]) -> float:
    if shape == "block":
        return size[0] * size[1] * size[2]
    if shape == "cylinder":
        return math.pi * size[0] ** 2 * size[1]
    return 4.0 / 3.0 * math.pi * size[0] ** 3


def _loguniform(rng, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _sample_one(seed: int, id: int, split: str | None) -> GraspObject:
    import numpy as np

    from .grasp import G

    rng = np.random.default_rng([_VIRTUAL_STREAM, seed, id])
    shapes, weights = list(VIRTUAL_SHAPES), list(VIRTUAL_SHAPES.values())
    for _ in range(_MAX_REDRAWS):
        shape = shapes[int(rng.choice(len(shapes), p=weights))]
        size = tuple(float(rng.uniform(lo, hi)) for lo, hi in VIRTUAL_SIZE[shape])
        mass = _loguniform(rng, *VIRTUAL_MASS)
        mu = float(rng.uniform(*VIRTUAL_MU))
        density = mass / _volume(shape, size)
        f_min = mass * G / (2.0 * mu)
        if (VIRTUAL_DENSITY[0] <= density <= VIRTUAL_DENSITY[1]
                and VIRTUAL_MIN_GRASP_FORCE[0] <= f_min <= VIRTUAL_MIN_GRASP_FORCE[1]):
            break
    else:  # pragma: no cover - the ranges overlap widely; this guards a future edit of them
        raise RuntimeError(f"sample_objects: no object within the documented ranges after "
                           f"{_MAX_REDRAWS} draws (seed {seed}, id {id}); check the VIRTUAL_* ranges")
    material = list(VIRTUAL_MATERIALS)[int(rng.integers(len(VIRTUAL_MATERIALS)))]
    props = VIRTUAL_MATERIALS[material]
    E = _loguniform(rng, *props["E"])
    nu = float(rng.uniform(*props["nu"]))
    roughness = _loguniform(rng, *props["roughness"])
    if shape == "block":
        half = (size[0] / 2.0, size[1] / 2.0)
        curvature_radius = _loguniform(rng, *VIRTUAL_BLOCK_CURVATURE_RADIUS)
    elif shape == "cylinder":
        half = (size[0], size[1] / 2.0)
        curvature_radius = size[0]
    else:
        half = (size[0], size[0])
        curvature_radius = size[0]
    fx, fy = VIRTUAL_COM_FRACTION[shape]
    com = (float(rng.uniform(-fx, fx)) * half[0], float(rng.uniform(-fy, fy)) * half[1])
    return GraspObject(
        id=id, name=f"virtual {material} {shape} {id}", shape=shape, mass=mass, mu=mu, size=size,
        curvature_radius=curvature_radius, E=E, nu=nu, roughness=roughness, com_offset=com,
        split=split, notes=f"sample_objects(seed={seed}): {material}, bulk density {density:.0f} kg/m^3, "
                           f"F_min {f_min:.2f} N")


def sample_objects(n: int, seed: int = 0, *, first_id: int = VIRTUAL_FIRST_ID,
                   split: str | None = "virtual") -> tuple[GraspObject, ...]:
    """``n`` procedurally sampled virtual training objects, ids ``first_id + i`` (1000, 1001, ...).

    Human-free demonstrations cost nothing in simulation, so the training set can hold any number of
    objects.  Each object draws, from the documented ranges of this module (the ``VIRTUAL_*``
    constants; each names its source or says it is our assumption):

    * a shape (:data:`VIRTUAL_SHAPES`) and its size (:data:`VIRTUAL_SIZE`), a mass (log-uniform,
      :data:`VIRTUAL_MASS`) and a friction coefficient (:data:`VIRTUAL_MU`), redrawn together until
      the bulk density lies in :data:`VIRTUAL_DENSITY` and ``F_min = m g / (2 mu)`` in
      :data:`VIRTUAL_MIN_GRASP_FORCE`;
    * a surface material (:data:`VIRTUAL_MATERIALS`) giving E, nu and the roughness Ra;
    * a centre-of-mass offset (:data:`VIRTUAL_COM_FRACTION`), and for a block a nominal flat-face
      ``curvature_radius`` (:data:`VIRTUAL_BLOCK_CURVATURE_RADIUS`).

    **The ranges were set without looking at the evaluation objects 8-16** (their catalog entries
    or any number derived from them), and no sampled object is one of them: the values are
    continuous draws, never copied from the catalog.

    Deterministic: object ``id`` depends only on ``(seed, id)`` (its own random stream), so the same
    seed gives the same objects, ``sample_objects(10)[:5] == sample_objects(5)``, and
    ``sample_objects(5, first_id=1005) == sample_objects(10)[5:]``.  The objects are plain
    :class:`GraspObject` s with ``split`` (default ``"virtual"``): pass them to ``generate_demos``,
    ``run_episode`` or ``evaluate_controller`` directly, or :func:`register` them to find them by id.

    >>> objs = sample_objects(3, seed=0)
    >>> [o.id for o in objs], objs == sample_objects(3, seed=0)
    ([1000, 1001, 1002], True)
    """
    n = _checks.integer("n", n, 0)
    seed = _checks.integer("seed", seed, 0)
    first_id = _checks.integer("first_id", first_id, VIRTUAL_FIRST_ID)
    if split is not None and (not isinstance(split, str) or not split.strip()):
        raise ValueError(f"split must be a non-empty string or None, got {split!r}")
    return tuple(_sample_one(seed, first_id + i, split) for i in range(n))


__all__ = ["GraspObject", "catalog", "get_object", "objects_in", "object_ids", "load_catalog",
           "register", "unregister", "splits",
           "SHAPES", "SPLITS", "DEFAULT_PATH",
           "Envelope", "envelope", "QUANTITIES", "per_pad_load", "contact_curvature", "sample_objects",
           "VIRTUAL_FIRST_ID"]

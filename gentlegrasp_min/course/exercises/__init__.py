"""Exercise checks: the same assertions grade a student's work and test the reference solution.

An exercise (id ``"<notebook>.<name>"``, e.g. ``"02.hex8_stiffness"``) has a title, the package's
reference implementation and checks (functions raising ``AssertionError``), registered by the chapter
modules ``chNN_*``.  :func:`check` prints a report for the student; :func:`record_check` is the grader's.
"""

from __future__ import annotations

import importlib
import pkgutil
import traceback
from dataclasses import dataclass, field
from typing import Any, Callable

#: MIME type of the result records :func:`record_check` sends to the grader over the kernel's messages.
GRADE_MIME = "application/vnd.gentlegrasp.grade+json"

PASS, FAIL, ERROR, TODO = "pass", "fail", "error", "not attempted"


@dataclass
class Exercise:
    """One exercise: its id, title, reference implementation and checks."""

    id: str
    title: str
    reference: str  # "module:attribute" of the package's reference implementation
    checks: list[tuple[str, Callable[[Any], None]]] = field(default_factory=list)

    def check(self, description: str):
        """Decorator that adds a check, a function ``f(student_object)`` raising AssertionError."""

        def deco(fn: Callable[[Any], None]) -> Callable[[Any], None]:
            self.checks.append((description, fn))
            return fn

        return deco

    def reference_object(self) -> Any:
        """Import and return the package's reference implementation."""
        module, _, attr = self.reference.partition(":")
        obj: Any = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
        return obj


_REGISTRY: dict[str, Exercise] = {}


def exercise(id: str, title: str, reference: str) -> Exercise:
    """Create and register an exercise (chapter modules call this at import)."""
    if id in _REGISTRY:
        raise ValueError(f"exercise id {id!r} is registered twice")
    ex = Exercise(id, title, reference)
    _REGISTRY[id] = ex
    return ex


def _load_chapters() -> None:
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("ch"):
            importlib.import_module(f"{__name__}.{info.name}")


def all_exercises() -> dict[str, Exercise]:
    """Every registered exercise, by id (loads all chapter modules)."""
    _load_chapters()
    return dict(sorted(_REGISTRY.items()))


def get_exercise(id: str) -> Exercise:
    """The exercise with this id; ``KeyError`` naming the known ids otherwise."""
    exercises = all_exercises()
    if id not in exercises:
        raise KeyError(f"unknown exercise {id!r}; known: {', '.join(exercises)}")
    return exercises[id]


@dataclass
class CheckResult:
    description: str
    status: str  # PASS, FAIL, ERROR or TODO
    message: str = ""


@dataclass
class CheckReport:
    """What :func:`check` found; ``passed`` is true when every check passed."""

    exercise_id: str
    title: str
    results: list[CheckResult]

    @property
    def passed(self) -> bool:
        return bool(self.results) and all(r.status == PASS for r in self.results)

    @property
    def attempted(self) -> bool:
        return not any(r.status == TODO for r in self.results)

    def summary(self) -> str:
        n_ok = sum(r.status == PASS for r in self.results)
        return f"{self.exercise_id}: {n_ok}/{len(self.results)} checks passed"

    def lines(self) -> list[str]:
        mark = {PASS: "PASS", FAIL: "FAIL", ERROR: "ERROR", TODO: "TODO"}
        out = [f"Exercise {self.exercise_id} — {self.title}"]
        if self.results and all(r.status == TODO for r in self.results):
            out.append("  Not attempted yet: replace `raise NotImplementedError()` with your code, "
                       "then run this cell again.")
            return out
        for r in self.results:
            line = f"  [{mark[r.status]:>5}] {r.description}"
            if r.message:
                line += f"\n          {r.message}"
            out.append(line)
        if self.passed:
            out.append("  All checks passed. Well done!")
        elif not self.attempted:
            out.append("  Some parts still raise NotImplementedError.")
        return out

    def __str__(self) -> str:
        return "\n".join(self.lines())

    def __repr__(self) -> str:
        return f"<CheckReport {self.summary()}>"

    def to_json(self) -> dict[str, Any]:
        return {"exercise": self.exercise_id, "title": self.title, "passed": self.passed,
                "attempted": self.attempted,
                "results": [r.__dict__ for r in self.results]}


def run_checks(ex: Exercise, obj: Any) -> CheckReport:
    """Run every check of ``ex`` on ``obj`` and collect the results (never raises)."""
    results = []
    for description, fn in ex.checks:
        try:
            fn(obj)
        except NotImplementedError:
            results.append(CheckResult(description, TODO, "raises NotImplementedError"))
        except AssertionError as exc:
            results.append(CheckResult(description, FAIL, str(exc) or "assertion failed"))
        except Exception as exc:  # the student's code crashed: show where, briefly
            tb = traceback.extract_tb(exc.__traceback__)
            where = f" (line {tb[-1].lineno} of {tb[-1].name})" if tb else ""
            results.append(CheckResult(description, ERROR, f"{type(exc).__name__}: {exc}{where}"))
        else:
            results.append(CheckResult(description, PASS))
    return CheckReport(ex.id, ex.title, results)


def check(exercise_id: str, obj: Any, *, quiet: bool = False) -> CheckReport:
    """Check a student's object against the exercise's assertions and print a readable report.

    Returns the :class:`CheckReport`.  Never raises for a wrong answer, so a notebook keeps running;
    the report tells what to fix.  What it prints is for the student only; grading runs the checks
    again itself (:func:`record_check`).
    """
    report = run_checks(get_exercise(exercise_id), obj)
    if not quiet:
        print(report)
    return report


def record_check(exercise_id: str, answer: Callable[[], Any], nonce: str) -> CheckReport:
    """The grader's check (not for notebooks): run the exercise's checks on ``answer()`` and send the
    result as one display message of type :data:`GRADE_MIME` tagged with ``nonce`` (the grader's secret
    for this cell).  ``answer`` looks the student's object up; a ``NameError`` becomes an ERROR.
    """
    ex = get_exercise(exercise_id)
    reference = False
    try:
        obj = answer()
    except NameError as exc:
        report = CheckReport(ex.id, ex.title, [CheckResult(
            "the exercise cell defines the answer", ERROR, f"{exc}: the exercise cell failed or was removed")])
    else:
        reference = is_reference(ex, obj)
        report = run_checks(ex, obj)
    from IPython.display import display

    display({GRADE_MIME: {"nonce": nonce, "report": report.to_json(), "is_reference": reference}}, raw=True)
    return report


def is_reference(ex: Exercise, obj: Any) -> bool:
    """Whether ``obj`` is the package's reference implementation of ``ex`` itself (the same object, or
    a function running the same code), i.e. imported rather than written."""
    try:
        ref = ex.reference_object()
    except Exception:  # noqa: BLE001 - a reference that cannot be imported is nobody's answer
        return False
    if obj is ref:
        return True
    code = getattr(obj, "__code__", None)
    return code is not None and code is getattr(ref, "__code__", None)


def checker_identities() -> dict[str, int]:
    """The ``id`` of every object the grader's checks rely on (this module's functions, the registry,
    each exercise and its checks), by name: compared before and after a graded run
    (:func:`changed_identities`), a change means the submission replaced part of the checker."""
    import sys

    module = sys.modules[__name__]
    out = {f"exercises.{name}": id(getattr(module, name, None))
           for name in ("check", "record_check", "run_checks", "get_exercise", "all_exercises", "is_reference",
                        "CheckReport", "CheckResult", "_REGISTRY", "assert_close", "as_number",
                        "as_floats", "precision", "LOW_PRECISION_ULPS", "checker_identities", "changed_identities",
                        "report_identities")}
    out["sys.modules[exercises]"] = id(module)
    for ex_id, ex in all_exercises().items():
        out[f"{ex_id}"] = id(ex)
        out[f"{ex_id}.checks"] = id(ex.checks)
        for i, (desc, fn) in enumerate(ex.checks):
            out[f"{ex_id}.checks[{i}]"] = id(fn)
    return out


def changed_identities(before: dict[str, int], *, _now=checker_identities) -> list[str]:
    """The names of :func:`checker_identities` whose object is not the one of ``before``."""
    now = _now()
    return sorted(k for k in set(before) | set(now) if before.get(k) != now.get(k))


def report_identities(before: dict[str, int], nonce: str, *, _changed=changed_identities) -> None:
    """The grader's last cell: send :func:`changed_identities` tagged with ``nonce`` (the functions
    it uses are bound when the module is imported, before any submitted code runs)."""
    from IPython.display import display

    display({GRADE_MIME: {"nonce": nonce, "changed": _changed(before)}}, raw=True)


#: how many units of its dtype's rounding a single-precision answer may be off (a few operations)
LOW_PRECISION_ULPS = 64


def as_floats(value):
    """``value`` as a float array that keeps a single-precision dtype (float32, float16): the checks
    compare such an answer at its own precision (:func:`precision`); anything else becomes float64."""
    import numpy as np

    out = np.asarray(value)
    if out.dtype.kind == "f" and out.dtype.itemsize < 8:
        return out
    return np.asarray(value, dtype=float)


def precision(*values) -> float:
    """The relative precision the least precise of ``values`` allows: 0 for float64 (the checks' own
    tolerances hold), :data:`LOW_PRECISION_ULPS` times the machine epsilon for a float32 or float16."""
    import numpy as np

    eps = [np.finfo(v.dtype).eps for v in map(np.asarray, values) if v.dtype.kind == "f" and v.dtype.itemsize < 8]
    return LOW_PRECISION_ULPS * float(max(eps)) if eps else 0.0


def as_number(value: Any, what: str) -> float:
    """The student's answer as one float; ``AssertionError`` naming ``what`` for anything else.  A
    float32 answer stays a numpy float32 (compared at its precision by :func:`assert_close`)."""
    import numpy as np

    try:
        out = as_floats(value)
    except (TypeError, ValueError):
        raise AssertionError(f"{what} must be a number, got {type(value).__name__}") from None
    if out.ndim != 0:
        raise AssertionError(f"{what} must be a single number, got an array of shape {out.shape}")
    return out[()] if out.dtype != np.float64 else float(out)


def assert_close(actual: Any, expected: Any, what: str, *, rtol: float = 1e-7, atol: float = 0.0) -> None:
    """``AssertionError`` with a readable message unless ``actual`` ≈ ``expected`` (numpy allclose).
    A single-precision ``actual`` is compared at its own precision (:func:`precision`)."""
    import numpy as np

    try:
        low = precision(actual)
    except (TypeError, ValueError):
        low = 0.0
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    if a.shape != e.shape:
        raise AssertionError(f"{what}: expected shape {e.shape}, got {a.shape}")
    if low:
        rtol, atol = max(rtol, low), max(atol, low * float(np.max(np.abs(e), initial=0.0)))
    if not np.allclose(a, e, rtol=rtol, atol=atol):
        err = np.max(np.abs(a - e))
        note = f", the precision of your {np.asarray(actual).dtype} answer" if low else ""
        raise AssertionError(f"{what}: largest difference {err:.3g} (expected within rtol={rtol:g}, "
                             f"atol={atol:g}{note})")


__all__ = ["Exercise", "CheckReport", "CheckResult", "check", "exercise", "get_exercise",
           "all_exercises", "run_checks", "record_check", "assert_close", "as_number", "as_floats",
           "precision", "GRADE_MIME", "is_reference", "checker_identities", "changed_identities",
           "report_identities"]

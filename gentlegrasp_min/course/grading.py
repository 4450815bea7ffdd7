"""Grading students' notebooks: the grader's notebook, one submission on a fresh kernel, a class.

The grader runs the instructor's notebook with the submission's exercise (and added) cells swapped in,
re-runs each check in a cell of its own and reads only results tagged with that cell's secret nonce
(why, and its limits: docs/design/course.md and the README's "Grading a class").
"""

from __future__ import annotations

import ast
import contextlib
import csv
import io
import os
import re
import secrets
import signal
import stat
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from .. import FAST_ENV
from .exercises import ERROR, FAIL, GRADE_MIME, PASS, TODO
from ..io import recover, write_pair
from .notebooks import BEGIN, cell_errors, course_notebooks, make_student_version, read

if TYPE_CHECKING:   # imported where used: nbformat (with jsonschema) is slow to import
    import nbformat

STATUS = {PASS: "PASS", FAIL: "FAIL", ERROR: "ERROR", TODO: "TODO"}
DEFAULT_TIMEOUT = 600.0

_SUSPECT = re.compile(r"gentlegrasp_min\.exercises|\bexercises\b|run_checks|record_check|get_exercise|"
                      r"sys\.modules|__builtins__|\bbuiltins\b|\bgc\b|\binspect\b|ctypes|GENTLEGRASP|"
                      r"IPython|get_ipython|display|sys\.stdout|os\.environ|subprocess|os\.system|"
                      r"__import__|importlib|\bexec\b|\beval\b")


@dataclass
class Graded:
    """One submission's grade: ``exercises`` maps exercise id to a :class:`CheckReport`-like dict
    (``exercise``, ``title``, ``passed``, ``attempted``, ``results``) with its ``status``."""

    path: Path
    notebook: str | None = None
    exercises: dict = field(default_factory=dict)
    reason: str = ""
    review: list[str] = field(default_factory=list)
    errors: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def student(self) -> str:
        return self.path.stem

    @property
    def n_passed(self) -> int:
        return sum(r["status"] == "PASS" for r in self.exercises.values())

    @property
    def passed(self) -> bool:
        return bool(self.exercises) and self.n_passed == len(self.exercises)


def exercise_status(report: dict) -> str:
    """PASS when every check passed; else FAIL if a check failed, ERROR if the code crashed, TODO."""
    statuses = [r["status"] for r in report["results"]]
    if statuses and all(s == PASS for s in statuses):
        return "PASS"
    for s in (FAIL, ERROR, TODO):
        if s in statuses:
            return STATUS[s]
    return "ERROR"


# --------------------------------------------------------------------------------------------------
# building the graded notebook


def check_calls(source: str) -> list[tuple[str, str]]:
    """``(exercise id, answer expression)`` of every ``check("id", expr)`` call in a cell's code."""
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return []
    calls = []
    for node in ast.walk(tree):
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "check"
                and len(node.args) >= 2 and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str)):
            calls.append((node.args[0].value, ast.unparse(node.args[1])))
    return calls


def _exercise_cell_ids(nb: nbformat.NotebookNode) -> list[str]:
    return [c.id for c in nb.cells if c.cell_type == "code" and BEGIN in c.source]


def find_course_notebook(nb: nbformat.NotebookNode) -> Path | None:
    """The solution notebook a submission was made from, or None."""
    courses = {p.name: p for p in course_notebooks()}
    named = nb.metadata.get("gentlegrasp_min", {}).get("generated_from")
    if isinstance(named, str) and named in courses:
        return courses[named]
    # course notebooks share generic cell ids ("cell-006"), so match cells by id *and* source: the
    # cells the course gave are usually untouched in a submission
    cells = {(c.get("id"), c.get("source")) for c in nb.cells}
    best, overlap = None, 0
    for path in courses.values():
        n = len(cells & {(c.get("id"), c.source) for c in read(path).cells})
        if n > overlap:
            best, overlap = path, n
    return best


def build_graded_notebook(solution: nbformat.NotebookNode, submission: nbformat.NotebookNode, *,
                          name: str = "notebook") -> tuple[nbformat.NotebookNode, dict[int, tuple[str, str]],
                                                           list[str], int]:
    """The notebook the grader runs: the solution's cells, the submission's exercise cells (matched by
    cell id) and added cells, and a grader cell with a fresh nonce in place of each ``check`` cell.

    Returns ``(notebook, {cell index: (exercise id, nonce)}, review notes, exercise cells found)``.  The
    first cell notes the identity of the checker's objects before any submitted code runs, the last
    one reports which changed (the notebook's metadata ``gentlegrasp_min_grader`` names its cell).
    """
    import nbformat

    stubs = {c.id: c for c in make_student_version(solution, name=name).cells}
    given = {c.id for c in solution.cells}
    exercise_ids = set(_exercise_cell_ids(solution))
    theirs = {c.get("id"): c for c in submission.cells if c.cell_type == "code"}
    added: dict[str | None, list] = {}
    anchor = None
    for c in submission.cells:
        if c.get("id") in given:
            anchor = c.id
        elif c.cell_type == "code":
            added.setdefault(anchor, []).append(c)

    out = nbformat.v4.new_notebook(metadata={"kernelspec": solution.metadata.get("kernelspec", {})})
    graders: dict[int, tuple[str, str]] = {}
    review: list[str] = []
    found = 0
    # before any submitted code: the checker's objects as they are, and the grader's functions bound
    tag, last_nonce = secrets.token_hex(4), secrets.token_hex(16)
    out.cells.append(nbformat.v4.new_code_cell(
        f"import gentlegrasp_min.course.exercises as _gg_ex_{tag}\n"
        f"_gg_ids_{tag} = _gg_ex_{tag}.checker_identities()\n"
        f"_gg_record_{tag}, _gg_report_{tag} = _gg_ex_{tag}.record_check, _gg_ex_{tag}.report_identities"))

    def student_cell(cell, label):
        hits = sorted(set(_SUSPECT.findall(cell.source)))
        if hits:
            review.append(f"{label} uses {', '.join(hits)}")
        out.cells.append(nbformat.v4.new_code_cell(cell.source))

    for cell in added.get(None, []):
        student_cell(cell, "an added cell")
    for cell in solution.cells:
        if cell.cell_type == "code":
            calls = check_calls(cell.source)
            if cell.id in exercise_ids:
                found += cell.id in theirs
                student_cell(theirs.get(cell.id, stubs[cell.id]), f"exercise cell {cell.id}")
            elif calls:
                for ex_id, expr in calls:
                    nonce = secrets.token_hex(16)
                    graders[len(out.cells)] = (ex_id, nonce)
                    out.cells.append(nbformat.v4.new_code_cell(
                        f"_gg_record_{tag}({ex_id!r}, lambda: ({expr}), {nonce!r});"))
            else:
                out.cells.append(nbformat.v4.new_code_cell(cell.source))
        for extra in added.get(cell.id, []):
            student_cell(extra, f"an added cell after {cell.id}")
    out.metadata["gentlegrasp_min_grader"] = {"identities": [len(out.cells), last_nonce]}
    out.cells.append(nbformat.v4.new_code_cell(f"_gg_report_{tag}(_gg_ids_{tag}, {last_nonce!r});"))
    return out, graders, review, found


# --------------------------------------------------------------------------------------------------
# running one submission


def _payloads(cell, nonce: str) -> list[dict]:
    return [o["data"][GRADE_MIME] for o in cell.get("outputs", [])
            if o.get("output_type") == "display_data" and isinstance(o.get("data", {}).get(GRADE_MIME), dict)
            and o["data"][GRADE_MIME].get("nonce") == nonce]


def _records(cell, nonce: str) -> list[dict]:
    return [p["report"] for p in _payloads(cell, nonce) if isinstance(p.get("report"), dict)]


def _identity_review(graded) -> list[str]:
    """What the graded run's last cell reported: the checker's objects that changed identity."""
    index, nonce = graded.metadata.get("gentlegrasp_min_grader", {}).get("identities", (None, None))
    if index is None or index >= len(graded.cells):
        return []
    got = [p.get("changed") for p in _payloads(graded.cells[index], nonce)]
    if len(got) != 1 or not isinstance(got[0], list):
        return ["the grader's integrity check sent no result (its cell did not run, or the display was replaced)"]
    if got[0]:
        names = ", ".join(map(str, got[0][:6])) + (" ..." if len(got[0]) > 6 else "")
        return [f"the checker's objects were replaced during the run ({names})"]
    return []


def static_review(path: Path, submission) -> list[str]:
    """What a submission shows for certain before it runs: the solution notebook's markers."""
    notes = []
    if any(BEGIN in (c.get("source") or "") for c in submission.cells):
        notes.append(f"holds the solution notebook's {BEGIN!r} markers (the solution notebook submitted?)")
    return notes


def _missing(ex_id: str, why: str) -> dict:
    return {"exercise": ex_id, "title": "", "passed": False, "attempted": True,
            "results": [{"description": "the grader's check ran", "status": ERROR, "message": why, "grader": True}]}


def grade_submission(path: str | os.PathLike, *, timeout: float = DEFAULT_TIMEOUT, fast: bool = True) -> Graded:
    """Grade one submitted notebook (never raises for a bad submission: the reason is in the result)."""
    path = Path(path)
    t0 = time.perf_counter()
    result = _not_a_notebook(path)   # never followed: a link may point at the solution or a grader's file
    if result is not None:
        return result
    result = Graded(path)
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    try:
        data = _read_no_follow(path)
        submission = nbformat.reads(data.decode("utf-8"), as_version=4)
        if not isinstance(submission.get("cells"), list):
            raise ValueError("no list of cells")
    except Exception as exc:
        result.reason = f"not a readable notebook ({type(exc).__name__}: {str(exc)[:120]})"
        return result
    course = find_course_notebook(submission)
    if course is None:
        result.reason = "not a notebook of this course (no exercise cell of any course notebook found)"
        return result
    result.notebook = course.name
    solution = read(course)
    graded, graders, result.review, found = build_graded_notebook(solution, submission, name=course.name)
    result.review[:0] = static_review(path, submission)
    if not found:
        result.reason = (f"none of {course.name}'s exercise cells is in the submission (were the cells "
                         "copied into a new notebook? the cell ids must match); graded as unsolved")
    env = {k: v for k, v in os.environ.items() if k != "GENTLEGRASP_CHECK_REPORT"}
    env.update({"MPLBACKEND": "Agg", "PYDEVD_DISABLE_FILE_VALIDATION": "1", "TQDM_DISABLE": "1"})
    if fast:
        env[FAST_ENV] = "1"
    else:
        env.pop(FAST_ENV, None)
    deadline = time.monotonic() + timeout
    with tempfile.TemporaryDirectory(prefix="gentlegrasp-grade-") as tmp:
        (Path(tmp) / path.name).write_bytes(data)  # the student's temporary copy, in the kernel's folder
        client = NotebookClient(graded, timeout=int(timeout), kernel_name="python3", allow_errors=True,
                                timeout_func=lambda cell: max(1, int(deadline - time.monotonic()) + 1),
                                resources={"metadata": {"path": tmp}})
        ran = False
        try:
            client.execute(env=env)  # cwd: the temporary folder (resources' path)
            ran = True
        except CellTimeoutError:
            result.reason = _join(result.reason, f"stopped after the time limit of {timeout:g} s")
        except DeadKernelError:
            result.reason = _join(result.reason, "the kernel died while running the notebook")
        except Exception as exc:  # the kernel could not start, or nbclient failed: this row says why
            result.reason = _join(result.reason, f"could not run ({type(exc).__name__}: {str(exc)[:160]})")
    for index, (ex_id, nonce) in graders.items():
        records = _records(graded.cells[index], nonce)
        if len(records) == 1 and records[0].get("exercise") == ex_id:
            report = records[0]
            if any(p.get("is_reference") is True for p in _payloads(graded.cells[index], nonce)):
                result.review.append(f"{ex_id}: the answer is the package's reference implementation itself")
        elif records:
            report = _missing(ex_id, "the grader's check produced more than one result: review this notebook")
            result.review.append(f"{ex_id}: several results")
        else:
            report = _missing(ex_id, result.reason or "the grader's check did not run")
        report["status"] = exercise_status(report)
        result.exercises[ex_id] = report
    if graders and ran:
        result.review += _identity_review(graded)
    result.errors = [e for e in cell_errors(graded) if e.ename != "NotImplementedError"
                     and e.cell_index not in graders]
    result.seconds = time.perf_counter() - t0
    return result


def _read_no_follow(path: Path) -> bytes:
    """The bytes of the regular file ``path``, never through a symbolic link (``O_NOFOLLOW``)."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise ValueError("not a regular file")
        return fh.read()


def _join(a: str, b: str) -> str:
    return f"{a}; {b}" if a else b


# --------------------------------------------------------------------------------------------------
# a class


def _end_with_parent(parent: int) -> None:
    """In a grading worker: end it, and the kernel it started, when the grader ``parent`` ends however
    it ends (on Linux the kernel delivers SIGTERM at the parent's death, ``PR_SET_PDEATHSIG``; a thread
    watching the parent does the same elsewhere and as a second line)."""
    import threading

    def end(*_):
        _kill_tree(os.getpid(), include_self=False)
        os._exit(1)

    signal.signal(signal.SIGTERM, end)
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass

    def watch():
        while os.getppid() == parent:
            time.sleep(0.5)
        end()

    threading.Thread(target=watch, daemon=True).start()


def _grade_in_worker(path: str, timeout: float, fast: bool, conn, parent: int | None = None) -> None:
    """Body of a grading worker process: grade one submission, send the result back through ``conn``."""
    if parent is not None:
        _end_with_parent(parent)
    try:
        graded = grade_submission(path, timeout=timeout, fast=fast)
    except BaseException as exc:  # a bug of the grader must still give this student a row
        graded = Graded(Path(path), reason=f"the grader failed ({type(exc).__name__}: {exc})")
    conn.send(graded)
    conn.close()


def _kill_tree(pid: int, *, include_self: bool = True) -> None:
    """Kill a worker and everything it started (its kernel runs in a session of its own: its whole
    process group goes too)."""
    try:
        import psutil  # a dependency of ipykernel

        proc = psutil.Process(pid)
        family = proc.children(recursive=True) + ([proc] if include_self else [])
    except Exception:
        family = []
    for p in family:
        with contextlib.suppress(Exception):
            if os.getpgid(p.pid) == p.pid and p.pid != os.getpgrp():
                os.killpg(p.pid, signal.SIGKILL)
        with contextlib.suppress(Exception):
            p.kill()
    if include_self:
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)


def _not_a_notebook(path: Path) -> Graded | None:
    """The row of an entry that is not a regular notebook file (never followed, never read), or None."""
    if path.is_symlink():
        return Graded(path, reason="a symbolic link, not a notebook: not read (submit the notebook file itself)",
                      review=["the submission is a symbolic link"])
    if path.is_dir():
        return Graded(path, reason="a folder named like a notebook, not a notebook: not graded")
    if path.exists() and not path.is_file():
        return Graded(path, reason="not a regular file: not read")
    return None


def grade_folder(folder: str | os.PathLike, *, timeout: float = DEFAULT_TIMEOUT, jobs: int = 2,
                 fast: bool = True, progress=print) -> list[Graded]:
    """Grade every ``*.ipynb`` in ``folder`` (not recursive), ``jobs`` at a time, in name order; a
    symbolic link, a folder or another entry that is not a notebook file gets a row saying so, unread.

    Each submission is graded in a worker process of its own (a fresh interpreter, started with
    ``spawn``) that starts the submission's kernel; a worker that outlives the time limit by a minute is
    killed with its kernel, and its student still gets a row.
    """
    import multiprocessing

    folder = Path(folder)
    if not folder.is_dir():
        raise FileNotFoundError(f"SUBMISSIONS must be a folder of notebooks, got {folder}")
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1:
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    if not (isinstance(timeout, (int, float)) and timeout > 0 and timeout == timeout):
        raise ValueError(f"timeout must be a number of seconds > 0, got {timeout!r}")
    paths = sorted(folder.glob("*.ipynb"))
    if not paths:
        raise FileNotFoundError(f"no *.ipynb submission in {folder}")
    results = {p: _not_a_notebook(p) for p in paths}
    results = {p: g for p, g in results.items() if g is not None}   # reported without being read

    ctx = multiprocessing.get_context("spawn")
    pending, running = [p for p in paths if p not in results], {}
    try:
        while pending or running:
            while pending and len(running) < jobs:
                path = pending.pop(0)
                receive, send = ctx.Pipe(duplex=False)
                worker = ctx.Process(target=_grade_in_worker, args=(os.fspath(path), timeout, fast, send, os.getpid()))
                worker.start()
                send.close()
                running[path] = (worker, receive, time.monotonic())
            for path, (worker, receive, started) in list(running.items()):
                if receive.poll(0.2):
                    try:
                        graded = receive.recv()
                    except (EOFError, OSError):
                        graded = Graded(path, reason="the grader's worker died")
                elif not worker.is_alive():
                    graded = Graded(path, reason="the grader's worker died")
                elif time.monotonic() - started > timeout + 60:
                    _kill_tree(worker.pid)
                    graded = Graded(path, reason=f"stopped after the time limit of {timeout:g} s (killed)")
                else:
                    continue
                worker.join(timeout=10)
                receive.close()
                del running[path]
                results[path] = graded
                if progress:
                    progress(f"  {graded.student}: {graded.n_passed}/{len(graded.exercises)} passed in "
                             f"{graded.seconds:.0f} s" + (f" ({graded.reason})" if graded.reason else ""))
    finally:
        for worker, receive, _ in running.values():
            _kill_tree(worker.pid)
    return [results[p] for p in paths]


def exercise_columns(grades: list[Graded]) -> list[str]:
    return sorted({ex for g in grades for ex in g.exercises})


def to_csv(grades: list[Graded]) -> str:
    """One row per student: each exercise's PASS/FAIL/ERROR/TODO, the total, the reason, review notes."""
    columns = exercise_columns(grades)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["student", "file", "notebook", *columns, "passed", "exercises", "reason", "review"])
    for g in grades:
        w.writerow([_cell(v) for v in [g.student, g.path.name, g.notebook or "",
                                       *(g.exercises[c]["status"] if c in g.exercises else "" for c in columns),
                                       g.n_passed, len(g.exercises), g.reason, "; ".join(g.review)]])
    return buf.getvalue()


def _cell(value):
    """A CSV cell a spreadsheet shows as text: one that starts like a formula (``= + - @``, a tab or a
    carriage return) gets a leading ``'``."""
    if isinstance(value, str) and value[:1] in ("=", "+", "-", "@", "\t", "\r"):
        return "'" + value
    return value


def summary_markdown(grades: list[Graded], *, timeout: float | None = None) -> str:
    """Per exercise: how many passed, failed, crashed, were not attempted, and the commonest failing check."""
    lines = [f"# Grades: {len(grades)} submission(s)", "",
             "| exercise | PASS | FAIL | ERROR | TODO | commonest failing check |",
             "| --- | --- | --- | --- | --- | --- |"]
    for ex in exercise_columns(grades):
        reports = [g.exercises[ex] for g in grades if ex in g.exercises]
        counts = Counter(r["status"] for r in reports)
        failing = Counter(x["description"] for r in reports for x in r["results"]
                          if x["status"] in (FAIL, ERROR) and not x.get("grader"))  # not: timed out, died
        common = f"{failing.most_common(1)[0][0]} ({failing.most_common(1)[0][1]})" if failing else "–"
        lines.append(f"| {ex} | {counts['PASS']} | {counts['FAIL']} | {counts['ERROR']} | {counts['TODO']} | "
                     f"{common.replace('|', '/')} |")
    unrun = [g for g in grades if g.reason]
    if unrun:
        lines += ["", "## Not (fully) graded", ""]
        lines += [f"- `{g.path.name}`: {g.reason}" for g in unrun]
    flagged = [g for g in grades if g.review]
    if flagged:
        lines += ["", "## To review by hand (code that could interfere with the checks)", ""]
        lines += [f"- `{g.path.name}`: {'; '.join(g.review)}" for g in flagged]
    if timeout is not None:
        lines += ["", f"Fast mode, a fresh kernel per submission, time limit {timeout:g} s per notebook; "
                      f"{sum(g.seconds for g in grades):.0f} s of grading in all."]
    return "\n".join(lines) + "\n"


def format_report(g: Graded) -> str:
    """A readable report of one graded notebook (what ``check`` prints)."""
    lines = [f"Checks in {g.path} ({g.notebook or 'no course notebook'}):"]
    for ex_id, r in g.exercises.items():
        n_ok = sum(x["status"] == PASS for x in r["results"])
        lines.append(f"  [{r['status']}] {ex_id} — {r['title']} ({n_ok}/{len(r['results'])})")
        for x in r["results"]:
            if x["status"] != PASS:
                lines.append(f"        {STATUS.get(x['status'], x['status'])}: {x['description']}: {x['message']}")
    for e in g.errors:
        lines.append(f"  cell {e.cell_index} of the graded run raised {e.ename}: {e.evalue}")
    if g.reason:
        lines.append(f"  note: {g.reason}")
    if g.review:
        lines.append(f"  to review: {'; '.join(g.review)}")
    if not g.exercises:
        lines.append("  (no exercise checks ran)")
    return "\n".join(lines)


def grade_notebook(path: str | os.PathLike, *, fast: bool = True, timeout: int = 600) -> dict:
    """Grade a (student's) notebook the way ``grade`` does (:func:`grade_submission`).

    Returns ``{"notebook", "reports": [CheckReport.to_json() + "status" ...], "errors": [CellError ...],
    "reason", "graded"}``.
    """
    g = grade_submission(path, fast=fast, timeout=timeout)
    return {"notebook": os.fspath(path), "reports": list(g.exercises.values()), "errors": g.errors,
            "reason": g.reason, "graded": g}


def format_grade(result: dict) -> str:
    """:func:`format_report` of a :func:`grade_notebook` result."""
    return format_report(result["graded"])


def write_grades(out, grades: list[Graded], *, timeout: float | None = None) -> tuple[Path, Path]:
    """Write ``out`` (:func:`to_csv`) and ``out`` with ``.md`` (:func:`summary_markdown`) as one
    all-or-nothing save (the old pair or the new one, never a mixture); files get the user's umask."""
    out = Path(out)
    md = out.with_suffix(".md")
    write_pair([(out, to_csv(grades).encode("utf-8")), (md, summary_markdown(grades, timeout=timeout).encode("utf-8"))])
    return out, md


def main_grade(folder, out, *, timeout: float = DEFAULT_TIMEOUT, jobs: int = 2, force: bool = False) -> int:
    """``grade``: grade a folder, write ``out`` (CSV) and ``out`` with ``.md`` (the summary)."""
    out = Path(out)
    if out.suffix.lower() != ".csv":
        raise ValueError(f"--out must name a .csv file, got {out}")
    md = out.with_suffix(".md")
    recover(md, [out])   # a grade killed while moving its pair into place is completed first
    for p in (out, md):
        if p.exists() and not force:
            raise FileExistsError(f"{p} exists; pass --force to replace it (or choose another --out)")
    print(f"grading the notebooks in {folder}, {jobs} at a time, fast mode, {timeout:g} s per notebook. "
          "This runs the students' code.")
    from ..sim.runner import sigterm_interrupts

    t0 = time.perf_counter()
    with sigterm_interrupts():   # SIGTERM ends the workers and kernels as Ctrl-C does
        grades = grade_folder(folder, timeout=timeout, jobs=jobs)
    write_grades(out, grades, timeout=timeout)
    print(summary_markdown(grades))
    print(f"{len(grades)} submission(s) graded in {time.perf_counter() - t0:.0f} s; wrote {out} and {md}")
    return 0

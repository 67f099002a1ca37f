"""The campaign directory: ``campaign.json`` (written atomically), run records, resume.

A campaign directory holds ``runs/*.h5`` (one file per run, named after the
plant and group; a task owns its path) and ``campaign.json``; files set
aside by a resume go to ``stale/``. `prepare_campaign` plans a new campaign
in a fresh directory, or, with ``resume``, replans the stored one and
refuses (`SpecError`, exit 2) when its identity differs: another spec (edited
gains, other ``--set``) or other plan options (``--samples``, ``--plants``,
``--sweep``). The message says what differs; nothing is written then, so a
refused resume never changes ``campaign.json``.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import fcntl
import json
import os
import shutil
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from .. import __version__
from ..atomic import OutputWriteError, atomic_write_text, refuse_non_regular
from ..comparison import plain_value
from ..errors import SpecError
from ..paths import INPUT_LIMITS, read_input_bytes
from ..runlog import finished_run
from ..spec import LoadedSpec
from ..specio import format_path
from ..status import PENDING
from .plan import CampaignPlan, PlantMode, RunTask, plan_campaign

CAMPAIGN_FILE = "campaign.json"
LOCK_FILE = "campaign.lock"
"""The campaign's lock file (`lock_campaign`): holds the PID of the robctl running the campaign."""
MAX_CAMPAIGN_BYTES = INPUT_LIMITS["campaign"].max_bytes
"""Largest ``campaign.json`` read (a record is about 1 kB; `robctl.campaign.plan.MAX_RUNS` of them fit)."""
MAX_DIFFERENCES_SHOWN = 5


class CampaignWriteError(OutputWriteError):
    """``campaign.json`` could not be written (full disk, read-only directory); the previous one is kept (exit 1)."""


def campaign_directory(out_dir: Path, name: str) -> Path:
    """``<out_dir>/<name>-campaign-<UTC timestamp>`` (a fresh directory)."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    path, i = out_dir / f"{name}-campaign-{stamp}", 0
    while path.exists():
        i += 1
        path = out_dir / f"{name}-campaign-{stamp}-{i}"
    return path


def prepare_campaign(
    loaded: LoadedSpec,
    out_dir: Path,
    samples: int | None = None,
    plants: PlantMode | None = None,
    sweeps: Sequence[str] = (),
    resume: Path | None = None,
) -> CampaignPlan:
    """The plan of a new campaign under ``out_dir``, or of the stored campaign ``resume``.

    On resume, options not given are taken from ``campaign.json``; the plan
    must then have the stored identity (`check_resume`).

    Raises
    ------
    SpecError
        No campaign at ``resume``, another spec's campaign, or an identity
        that differs (each difference named).
    """
    if resume is None:
        return plan_campaign(loaded, campaign_directory(out_dir, loaded.spec.name), samples, plants or "random", sweeps)
    if not Path(resume).is_dir():
        raise SpecError(f"{resume}: no such campaign directory", path="--resume")
    stored = read_campaign(resume)
    if stored.get("spec_name") != loaded.spec.name:
        raise SpecError(
            f"{resume} is a campaign of spec '{stored.get('spec_name')}', not '{loaded.spec.name}'", path="--resume"
        )
    options = stored.get("options") or {}
    plan = plan_campaign(
        loaded,
        Path(resume),
        samples if samples is not None else options.get("samples"),
        plants or options.get("plants") or "random",
        list(sweeps) or options.get("sweep") or [],
    )
    check_resume(stored, plan)
    return plan


def check_resume(stored: dict[str, Any], plan: CampaignPlan) -> None:
    """Refuse to resume a stored campaign with another identity than ``plan``'s.

    Compared: the plan options, the resolved spec's hash (with the keys that
    differ, from the stored ``spec``), and each stored run's spec hash
    (which also covers files of older robctl versions without ``identity``).
    """
    differences = []
    old = stored.get("identity") or {
        "samples": (stored.get("options") or {}).get("samples"),
        "plants": (stored.get("options") or {}).get("plants"),
        "sweep": (stored.get("options") or {}).get("sweep") or [],
    }
    for key in ("samples", "plants", "sweep"):
        if old.get(key) != plan.identity[key]:
            differences.append(
                f"--{key}: the campaign has {_show(old.get(key))}, this resume {_show(plan.identity[key])}"
            )
    spec_differs = "spec_sha256" in old and old["spec_sha256"] != plan.identity["spec_sha256"]
    runs = stored.get("runs") if isinstance(stored.get("runs"), list) else []
    if not differences and len(runs) == len(plan.tasks):
        spec_differs |= any(
            isinstance(r, dict) and r.get("spec_sha256") not in (None, t.spec_sha256) for r, t in zip(runs, plan.tasks)
        )
    if spec_differs:
        keys = data_differences(stored.get("spec"), plan.spec_data) if isinstance(stored.get("spec"), dict) else []
        differences.append(
            "the spec differs" + (f" at {', '.join(keys)}" if keys else "") + " (edited spec or other --set)"
        )
    if differences:
        raise SpecError(
            f"{plan.directory} is another campaign; refusing to resume: " + "; ".join(differences), path="--resume"
        )


def _show(value: Any) -> str:
    if value is None:
        return "none"
    return ", ".join(map(str, value)) or "none" if isinstance(value, list) else str(value)


def data_differences(old: Any, new: Any, path: tuple[Any, ...] = ()) -> list[str]:
    """Key paths (``controller.kp``) where two spec data trees differ, at most `MAX_DIFFERENCES_SHOWN`."""
    if isinstance(old, dict) and isinstance(new, dict):
        found: list[str] = []
        for key in list(old) + [k for k in new if k not in old]:
            if key not in old or key not in new:
                found.append(format_path((*path, key)))
            else:
                found += data_differences(old[key], new[key], (*path, key))
            if len(found) >= MAX_DIFFERENCES_SHOWN:
                return found[:MAX_DIFFERENCES_SHOWN]
        return found
    return [] if old == new else [format_path(path) or "(the whole spec)"]


# -- run records ---------------------------------------------------------------------


def record_head(task: RunTask) -> dict[str, Any]:
    """The record of a run not run yet (status ``pending``)."""
    return {
        "index": task.index,
        "plant": task.plant,
        "group": task.group,
        "controller": task.controller,
        "overrides": list(task.overrides),
        "file": task.path,
        "spec_sha256": task.spec_sha256,
        "status": PENDING,
        "error": "",
        "reason": "",
        "warning": "",
        "resumed": False,
        "wall_time_s": None,
        "cpu_time_s": None,
        "metrics": {},
    }


def summary_metrics(summary: dict[str, Any]) -> dict[str, Any]:
    """A run's summary as JSON-ready metrics (no status, controller or ``const.*`` keys)."""
    return {
        k: plain_value(v)
        for k, v in summary.items()
        if k not in ("status", "controller") and not k.startswith("const.")
    }


def finished_record(task: RunTask) -> dict[str, Any] | None:
    """The record of ``task`` from its run file, if that file is a finished run of this very task."""
    run = finished_run(Path(task.path), task.spec_sha256)
    if run is None:
        return None
    attrs = run.attrs
    record = record_head(task)
    record.update(
        status=attrs["status"],
        reason=str(attrs.get("reason", "")),
        resumed=True,
        wall_time_s=attrs.get("wall_time_s"),
        metrics=summary_metrics(run.summary),
    )
    return record


def set_aside(paths: Iterable[Path], directory: Path) -> list[Path]:
    """Move stale run files (and ``.partial`` leftovers) to ``directory/stale`` (nothing is deleted)."""
    moved = []
    for path in paths:
        if not path.exists():
            continue
        stale = directory / "stale"
        stale.mkdir(exist_ok=True)
        target, i = stale / path.name, 0
        while target.exists():
            i += 1
            target = stale / f"{path.name}.{i}"
        shutil.move(str(path), target)
        moved.append(target)
    return moved


def resumable(plan: CampaignPlan, records: list[dict[str, Any]]) -> list[RunTask]:
    """Fill the records of finished tasks; set aside stale files and partial leftovers; the tasks to run."""
    todo = []
    stale = sorted((plan.directory / "runs").glob("*.partial"))
    for task in plan.tasks:
        record = finished_record(task)
        if record is not None:
            records[task.index] = record
        else:
            todo.append(task)
            stale.append(Path(task.path))
    set_aside(stale, plan.directory)
    return todo


# -- the lock ------------------------------------------------------------------------


@contextlib.contextmanager
def lock_campaign(directory: Path) -> Iterator[Path]:
    """Hold the campaign directory's advisory lock for the block; refuse if another process holds it.

    The lock is ``fcntl.flock`` on `LOCK_FILE` in the directory, which holds
    the holder's PID. The kernel releases it when the holder exits, however
    it exits (a SIGKILL included), so a dead holder's lock is simply taken
    over. The file is removed, still locked, when the block ends; a process
    that locked a file just removed sees that its inode is no longer the
    directory's and tries again.

    Parameters
    ----------
    directory : Path
        The campaign directory (created if needed).

    Yields
    ------
    Path
        The lock file.

    Raises
    ------
    SpecError
        Another process holds the lock (``--resume``, naming its PID), or the
        lock file cannot be created.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / LOCK_FILE
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o644)
        except OSError as err:
            raise SpecError(
                f"{path}: cannot create the campaign's lock file: {err.strerror or err}", path="--resume"
            ) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            holder = _lock_holder(fd)
            os.close(fd)
            if err.errno not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EACCES):
                raise SpecError(
                    f"{path}: cannot lock the campaign directory: {err.strerror or err}", path="--resume"
                ) from None
            raise SpecError(
                f"{directory} is in use by another robctl (PID {holder}, lock file {path}): "
                "wait for it to finish, or stop it, then resume",
                path="--resume",
            ) from None
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(path, follow_symlinks=False))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # removed (or replaced) by the holder that just finished: lock the new one
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        os.fsync(fd)
    except OSError:
        pass  # the lock holds without the PID; a refused process then shows "unknown"
    try:
        yield path
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)
        os.close(fd)


def _lock_holder(fd: int) -> str:
    """The PID written in a lock file (``unknown`` if unreadable)."""
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
    except OSError:
        return "unknown"
    return text if text.isdigit() else "unknown"


# -- campaign.json -------------------------------------------------------------------


def write_campaign(plan: CampaignPlan, records: list[dict[str, Any]], aggregate_rows: list[dict[str, Any]]) -> Path:
    """Write ``campaign.json`` atomically: a complete new file replaces the old one, or nothing changes.

    Raises
    ------
    CampaignWriteError
        The file could not be written; the temporary file is removed and the
        previous ``campaign.json`` is untouched.
    """
    data = {
        "robctl_version": __version__,
        "spec_name": plan.spec_name,
        "spec_file": plan.spec_file,
        "updated": _dt.datetime.now(_dt.timezone.utc).isoformat(),
        "options": plan.options,
        "identity": plan.identity,
        "spec": plan.spec_data,
        "notes": plan.notes,
        "plants": [asdict(p) for p in plan.plants],
        "settings": [list(s) for s in plan.settings],
        "runs": records,
        "aggregate": aggregate_rows,
    }
    path = plan.directory / CAMPAIGN_FILE
    text = json.dumps(data, indent=1, allow_nan=False, default=str)
    try:
        refuse_non_regular(path, str(path))
        atomic_write_text(path, text, "campaign file")
    except (OutputWriteError, SpecError) as err:
        raise CampaignWriteError(f"{err}; the previous one is kept") from None
    return path


def read_campaign(directory: Path) -> dict[str, Any]:
    """``campaign.json`` of a campaign directory (or the file itself).

    Raises
    ------
    SpecError
        Missing, not a regular file (a FIFO would block the read), larger
        than `MAX_CAMPAIGN_BYTES`, not JSON, nested too deep, or not a
        campaign file (no ``runs`` list).
    """
    path = Path(directory)
    path = path / CAMPAIGN_FILE if path.is_dir() else path
    if not path.exists() and not path.is_symlink():
        raise SpecError(f"{path}: no campaign here (campaign.json missing)")
    text = read_input_bytes(path, MAX_CAMPAIGN_BYTES, "campaign file")
    try:
        data = json.loads(text.decode("utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise SpecError(f"{path}: not a campaign file ({err})") from None
    except RecursionError:
        raise SpecError(f"{path}: not a campaign file (nested too deep)") from None
    if (
        not isinstance(data, dict)
        or not isinstance(data.get("runs"), list)
        or not all(isinstance(r, dict) for r in data["runs"])
    ):
        raise SpecError(f"{path}: not a campaign file (no list of run records)")
    return data

"""Monte-Carlo campaigns: many true plants × parameter settings × controllers, in process or on Dask.

One concern per module:

- `robctl.campaign.plan`: plants drawn from the uncertainty set, ``--sweep``
  settings, one self-contained single-controller spec per run (`RunTask`);
- `robctl.campaign.execute`: running tasks, alone or batched, with the
  per-worker caches of built experiments and controllers;
- `robctl.campaign.reuse`: reused controllers, one per thread, their
  ``reset()`` verified before reuse;
- `robctl.campaign.cluster`: Dask (a local cluster or ``--scheduler``),
  worker checks, stopping workers on an interrupt;
- `robctl.campaign.store`: the campaign directory, ``campaign.json``, the
  resume identity;
- `robctl.campaign.aggregate`: statistics per group over the plants;
- `robctl.campaign.run`: `run_campaign`, which ties them together.

The campaign directory
----------------------
``runs/p<plant>-<group>.h5``
    One run file per run (`robctl.runlog`), written by whichever process
    runs the task; a task owns its path, so a retried task overwrites its own
    partial file and never writes a ``-1`` copy.
``stale/``
    Files a resume set aside (partial leftovers, runs of another spec).
``campaign.json``
    Replaced atomically (written to ``campaign.json.tmp``, flushed to disk,
    renamed; on a write failure the temporary file is removed and the old
    file stays whole). A JSON object with the keys:

    - ``robctl_version``, ``spec_name``, ``spec_file``, ``updated`` (ISO 8601 UTC);
    - ``options``: ``samples`` (int or null), ``plants`` (``random`` /
      ``vertices`` / ``grid``), ``sweep`` (list of ``KEY=V1,V2`` strings);
    - ``identity`` (absent in files of older robctl versions):
      ``spec_sha256`` of the resolved spec plus the three options. A resume
      with another identity is refused (exit 2) and names what differs;
    - ``spec``: the resolved spec data (to name the keys that differ);
    - ``notes``: list of str; ``plants``: list of ``{index, delta, seed,
      kind}``; ``settings``: list of lists of ``KEY=VALUE`` overrides;
    - ``runs``: one record per run in plan order: ``index``, ``plant``,
      ``group``, ``controller``, ``overrides``, ``file``, ``spec_sha256``,
      ``status`` (``pending`` / ``ok`` / ``diverged`` / ``interrupted`` /
      ``error``), ``error``, ``reason``, ``warning`` (set on the run where a
      worker found that the controller's ``reset()`` keeps state, so that
      it is rebuilt per run: `robctl.campaign.reuse`), ``resumed``, ``wall_time_s``,
      ``cpu_time_s`` and ``metrics`` (the run's summary: floats, lists of
      floats, null for NaN);
    - ``aggregate``: per group, ``group``, ``controller``, the counts
      ``runs``, ``ok``, ``diverged``, ``failed``, ``pending``,
      ``guaranteed``, ``violated`` and ``stats``: metric → ``{median, p95,
      worst, n}`` (`robctl.campaign.aggregate.aggregate`).

Keys are only ever added to this format, never renamed or removed.

Interrupts: Ctrl-C (SIGINT) or SIGTERM ends a campaign cleanly: each open
run file is finished as ``interrupted``, ``campaign.json`` records every run
(the ones not run as ``pending``), no worker traceback is printed, and
``robctl run`` exits with code 1; ``--resume DIR`` continues it.
"""

from __future__ import annotations

from .aggregate import AGGREGATE_METRICS, TIMING_METRICS, aggregate, best_groups, deterministic_metrics, flat_rows
from .execute import Batch, batch_tasks, execute_batch, execute_task
from .plan import (
    MAX_RUNS,
    PLANT_MODES,
    CampaignPlan,
    PlantDraw,
    RunTask,
    draw_plants,
    expand_sweeps,
    parse_sweep,
    plan_campaign,
    plant_seed_sequence,
)
from .run import CampaignResult, choose_workers, execute_tasks, run_campaign, run_tasks, task_runner
from .store import (
    CAMPAIGN_FILE,
    CampaignWriteError,
    campaign_directory,
    finished_record,
    prepare_campaign,
    read_campaign,
    write_campaign,
)

__all__ = [
    "AGGREGATE_METRICS",
    "CAMPAIGN_FILE",
    "MAX_RUNS",
    "PLANT_MODES",
    "TIMING_METRICS",
    "Batch",
    "CampaignPlan",
    "CampaignResult",
    "CampaignWriteError",
    "PlantDraw",
    "RunTask",
    "aggregate",
    "batch_tasks",
    "best_groups",
    "campaign_directory",
    "choose_workers",
    "deterministic_metrics",
    "draw_plants",
    "execute_batch",
    "execute_task",
    "execute_tasks",
    "expand_sweeps",
    "finished_record",
    "flat_rows",
    "parse_sweep",
    "plan_campaign",
    "plant_seed_sequence",
    "prepare_campaign",
    "read_campaign",
    "run_campaign",
    "run_tasks",
    "task_runner",
    "write_campaign",
]

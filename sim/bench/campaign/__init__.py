"""The campaign benchmark (``python -m sim.bench``): does the elastic strip beat the alternatives?

Seeded episodes of :func:`sim.episode.run_episode` (the loop of ``python -m sim.dynamic``, no
recording) over a grid of difficulty, obstacle mode x obstacle count x obstacle speed, for every
strategy of :mod:`sim.bench.strategies`:

- :mod:`~sim.bench.campaign.jobs`: the grid, one :class:`Job` per episode, :func:`run_job`;
- :mod:`~sim.bench.campaign.executors`: the executor seam (:func:`make_executor`,
  :class:`SerialExecutor`, a process pool, Dask) and :func:`run_campaign` (a worker that dies
  costs its episode one retry, then an error record);
- :mod:`~sim.bench.campaign.dask_executor`: :class:`DaskExecutor`, a local cluster or a running
  scheduler (the ``cluster`` extra);
- :mod:`~sim.bench.campaign.store` and :mod:`~sim.bench.campaign.fingerprint`: the results in
  JSON lines, keyed by episode, and what a resume must match;
- :mod:`~sim.bench.campaign.execution`: ``--dask``, ``--resume`` and the run of the command line;
- :mod:`~sim.bench.campaign.progress`: the progress line;
- :mod:`~sim.bench.campaign.aggregate`: metrics per strategy and cell;
- :mod:`~sim.bench.campaign.targets`: the targets computed from them;
- :mod:`~sim.bench.campaign.document`: the JSON document and its Markdown.

Caveat: ``replan-ompl`` plans under a time limit, so a plan that needs about that long may
succeed or not depending on the machine's load.
"""

from sim.bench.campaign.aggregate import OURS, aggregate, failure_analysis, strip_wall, summarise
from sim.bench.campaign.dask_executor import DaskExecutor
from sim.bench.campaign.document import build_report, markdown
from sim.bench.campaign.executors import (
    EXECUTORS,
    SerialExecutor,
    error_record,
    make_executor,
    run_campaign,
)
from sim.bench.campaign.fingerprint import code_version, episode_key
from sim.bench.campaign.jobs import (
    DURATION,
    LEGS,
    Job,
    episode_configs,
    feasible,
    reason_class,
    reproduce,
    run_job,
)
from sim.bench.campaign.progress import CampaignProgress
from sim.bench.campaign.store import STORE_NAME, EpisodeStore
from sim.bench.campaign.targets import check_targets, wall_targets

__all__ = [
    "DURATION",
    "EXECUTORS",
    "LEGS",
    "OURS",
    "STORE_NAME",
    "CampaignProgress",
    "DaskExecutor",
    "EpisodeStore",
    "Job",
    "SerialExecutor",
    "aggregate",
    "build_report",
    "check_targets",
    "code_version",
    "episode_configs",
    "episode_key",
    "error_record",
    "failure_analysis",
    "feasible",
    "make_executor",
    "markdown",
    "reason_class",
    "reproduce",
    "run_campaign",
    "run_job",
    "strip_wall",
    "summarise",
    "wall_targets",
]

"""``auv-mj sweep``: one scenario run over axes of ``--set`` keys, on local processes or Dask.

    auv-mj sweep SPEC [--out DIR] [--workers N] [--scheduler ADDRESS] [--quiet]
                 [--dry-run] [--no-figures]

SPEC is a TOML file (or the name of a shipped one in ``auv_mj/sweeps/``) naming a base
scenario, fixed overrides and axes; the runs are the product of the axes (per group, when the
spec has groups). Every run's scenario is resolved and validated before anything runs. Each
finished run is appended to ``DIR/journal.jsonl`` as one complete JSON line (flushed and
fsynced), and ``DIR/results.csv`` (and ``results.parquet`` when pyarrow imports) are rebuilt
from the journal by write-then-rename, sorted by run index. Rerunning the same command skips
every run whose id (a hash of its resolved scenario) is in the journal. ``docs/sweeps.md``
documents the spec format, the columns and the shipped sweeps.

Exit status: 0 every planned run has a row (whatever its status: ok, diverged or error);
1 some runs are missing because a worker process or the cluster failed (rerun to resume);
2 bad input (nothing ran); 130/143 interrupted by SIGINT/SIGTERM (finished rows kept).

The modules, in the order a sweep uses them:

- :mod:`~auv_mj.sweep.spec`: the spec read and validated (SpecError, axes, groups, the
  ``figures`` and ``outcome`` tables, the known metrics);
- :mod:`~auv_mj.sweep.planning`: the spec expanded into every run, resolved (run ids,
  overrides);
- :mod:`~auv_mj.sweep.worker`: one run simulated into a row (what workers execute,
  ``code_version``);
- :mod:`~auv_mj.sweep.table`: the rows joined with the plan and classified (``outcome``);
- :mod:`~auv_mj.sweep.store`: the journal, results.csv / results.parquet, the folder lock;
- :mod:`~auv_mj.sweep.report`: summary.md, layout.json, the figures;
- :mod:`~auv_mj.sweep.execution`: the executors (processes, Dask), progress, signals and
  :func:`sweep` (run or resume);
- :mod:`~auv_mj.sweep.cli`: ``main(argv)``.
"""

from auv_mj.sweep.cli import main
from auv_mj.sweep.execution import (
    EXIT_INCOMPLETE,
    EXIT_INPUT,
    EXIT_INTERRUPTED,
    EXIT_OK,
    InlineExecutor,
    Progress,
    sweep,
)
from auv_mj.sweep.planning import Run, plan, run_id
from auv_mj.sweep.report import figure_layout, summary_markdown
from auv_mj.sweep.spec import (
    AXIS_KINDS,
    DEFAULT_METRICS,
    KNOWN_METRICS,
    OUTCOMES,
    Axis,
    Group,
    InputError,
    Outcome,
    Spec,
    SpecError,
    builtin_sweeps,
    load_spec,
    parse_spec,
)
from auv_mj.sweep.store import (
    JOURNAL,
    RESULTS_CSV,
    RESULTS_PARQUET,
    TIMING_COLUMNS,
    Journal,
    read_csv_rows,
    read_journal,
    write_tables,
)
from auv_mj.sweep.table import outcome, table_rows
from auv_mj.sweep.worker import code_version, execute, flatten

__all__ = [
    "AXIS_KINDS",
    "DEFAULT_METRICS",
    "EXIT_INCOMPLETE",
    "EXIT_INPUT",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "JOURNAL",
    "KNOWN_METRICS",
    "OUTCOMES",
    "RESULTS_CSV",
    "RESULTS_PARQUET",
    "TIMING_COLUMNS",
    "Axis",
    "Group",
    "InlineExecutor",
    "InputError",
    "Journal",
    "Outcome",
    "Progress",
    "Run",
    "Spec",
    "SpecError",
    "builtin_sweeps",
    "code_version",
    "execute",
    "figure_layout",
    "flatten",
    "load_spec",
    "main",
    "outcome",
    "parse_spec",
    "plan",
    "read_csv_rows",
    "read_journal",
    "run_id",
    "summary_markdown",
    "sweep",
    "table_rows",
    "write_tables",
]

"""Many cases at once: batch reconstruction on local processes or a Dask cluster, synthetic sets, scores.

- :func:`run_batch` (:mod:`invrecon.batch.engine`): every case file of a folder or list file, grouped
  by :func:`structure_key` so that each worker compiles a structure once, solved on local processes,
  in this process or on a Dask distributed cluster, into a Parquet results folder that a resumed
  batch completes (:mod:`invrecon.batch.results`, :func:`read_results`);
- :func:`write_synthetic_set` (:mod:`invrecon.batch.synthetic`): random front-to-side collisions drawn
  from the priors, with their truth and evidence from a finer simulation than the solve's;
- :func:`score_results` (:mod:`invrecon.batch.score`): the impact-speed errors and the coverage of the
  95 % intervals of a synthetic set's results.

Importing this package imports neither JAX nor pyarrow (the workers set their thread limits first);
docs/batch.md describes the command and a cluster.
"""

from invrecon.batch.cases import BatchInputError, CaseFile, find_case_files, structure_key
from invrecon.batch.engine import BatchSummary, plan_chunks, run_batch
from invrecon.batch.results import COLUMNS, read_results
from invrecon.batch.score import Score, score_results
from invrecon.batch.synthetic import synthetic_case, write_synthetic_set

__all__ = [
    "COLUMNS",
    "BatchInputError",
    "BatchSummary",
    "CaseFile",
    "Score",
    "find_case_files",
    "plan_chunks",
    "read_results",
    "run_batch",
    "score_results",
    "structure_key",
    "synthetic_case",
    "write_synthetic_set",
]

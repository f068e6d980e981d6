"""Where the work runs: one interface (:class:`Executor`: tasks each in a fresh process, their
results streamed back) over local forked processes and a Dask cluster; the forest's and the
experiment's tasks for a cluster are in :mod:`.forest_tasks` and :mod:`.experiment_tasks`."""

from hexcache.execute.base import Executor as Executor
from hexcache.execute.cluster import ClusterError as ClusterError
from hexcache.execute.cluster import ClusterExecutor as ClusterExecutor
from hexcache.execute.forked import ForkedExecutor as ForkedExecutor
from hexcache.execute.forked import WorkerFailedError as WorkerFailedError
from hexcache.execute.forked import run_forked as run_forked

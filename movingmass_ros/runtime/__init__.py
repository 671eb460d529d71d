"""How the package's processes run: real-time scheduling and heap freezing of a control-path process
(``realtime``, the one place that sets SCHED_FIFO), the preview plan worker process (``plan_worker``) and
the gain schedule's cache file (``schedule_cache``). The numerics (``core``) know none of this."""

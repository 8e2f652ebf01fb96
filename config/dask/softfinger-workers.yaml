# Dask settings for the workers of `softfinger design` sweeps: `DASK_CONFIG=<this folder>
# dask worker ...` (docs/design.md, "Scale"). The command's own local workers use the same
# (softfinger_ros.tools.design.LOCAL_WORKER_CONFIG); each setting gave compute back to the
# designs (docs/benchmarks.md).
distributed:
  worker:
    profile:
      enabled: false          # its 10 ms stack samples take the GIL from the designs
  nanny:
    pre-spawn-environ:
      MALLOC_TRIM_THRESHOLD_: null    # unset: glibc's own trimming (fewer page faults)
  admin:
    tick:
      interval: 1s            # the event loop's 20 ms tick woke the worker's main thread
      limit: 60s

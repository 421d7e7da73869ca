"""Fleet replay: many logs, one table, on Dask.

Each log is one task on a Dask worker, and the task is the ordinary replay of that log
(:func:`roadest_can.replay.replay`), so every per-log output is byte-identical to ``roadest-can
replay`` of it. The modules, each with one job:

* :mod:`.sources`: command-line arguments (files, directories, globs) to the list of logs.
* :mod:`.digest`: digests of inputs and of the config, which decide whether an output is current.
* :mod:`.summary`: one log's estimates CSV to its row figures (time per status and road class,
  theta quantiles, low-friction events).
* :mod:`.task`: the work of one log on a worker: skip when current, replay into temporary files,
  rename, summarise; any failure becomes the row's error.
* :mod:`.engine`: the Dask side: a client on an existing scheduler or a ``LocalCluster``, one
  task per log, progress.
* :mod:`.report`: the fleet table (Parquet and CSV), ``fleet.md`` and the figure.

Only :mod:`.engine` imports Dask and only :mod:`.report` pandas and matplotlib: they are the
``[fleet]`` extra, which the gateway daemon never needs.
"""

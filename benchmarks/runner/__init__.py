"""The one runner of the benchmarks: run specs in, one results database out.

- :mod:`~benchmarks.runner.identity`: file hashes, a planner's full parameters, the run id;
- :mod:`~benchmarks.runner.provenance`: the provenance block every result records;
- :mod:`~benchmarks.runner.workers`: the one worker set-up (it ends with its parent);
- :mod:`~benchmarks.runner.tasks`: what a worker executes, by module path;
- :mod:`~benchmarks.runner.executors`: local processes, inline or Dask, and the one Ctrl-C path;
- :mod:`~benchmarks.runner.database`: SQLite in OMPL's benchmark schema;
- :mod:`~benchmarks.runner.paths`: the database, its CSV export, summary and plot;
- :mod:`~benchmarks.runner.run`: the run loop (resume, retry, export);
- :mod:`~benchmarks.runner.kinds`: the arena and the sweep as run kinds;
- :mod:`~benchmarks.runner.flight_task`: the one place a benchmark flies a Mission;
- :mod:`~benchmarks.runner.cli`: the shared command line.

The results page of a database: ``python -m benchmarks.results DB``.
"""

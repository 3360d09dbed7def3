"""The bench, beside the product: benchmarks runnable as ``uavplan bench NAME``.

One module per benchmark (``sim``, ``eval``, ``children``, ``faults``, ``load``, ``mtsp``,
``operators``, ``plan``, ``runtime``, ``wind``), each with a ``main(argv)`` that prints one
JSON document; ``uavplan bench NAME ARGS`` and ``python -m benchmarks.NAME ARGS`` are the same.
Besides them: ``machine`` (the code snapshot and load average every benchmark records),
``cluster`` (the loopback Ray cluster the load benchmark and the cluster tests own),
``plain_survey`` (issue [16/18]'s independent plain survey), ``data/`` (eil51.tsp) and
``scenarios/`` (the plain-survey comparison's scenarios).

The bench imports the product (``planning``, ``workers``, ``orchestrator``, ``scenarios``,
``results``); the product never imports the bench (``uavplan bench`` finds a module by its
name in ``orchestrator.cli._BENCHES``).
"""

"""Benchmarks runnable as ``uavplan bench ...``; each returns one JSON-able dict."""

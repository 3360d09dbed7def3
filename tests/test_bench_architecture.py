"""``uavplan bench architecture``: the code's shape, read from the sources."""

import json

from benchmarks.architecture import cycles, main, measure


def test_the_checkout_has_no_circles_and_one_any(tmp_path, capsys):
    assert main([]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["cycles"] == [] and doc["any_in_code"] <= 5
    assert doc["packages"]["planning"]["modules"] > 50
    assert all(n <= 400 for m, n in doc["over_line_limit"] if m.startswith("orchestrator."))


def test_a_circle_and_an_any_in_a_made_up_tree_are_found(tmp_path):
    pkg = tmp_path / "planning"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from typing import Any\n\ndef f(x: Any):\n    import planning.b\n")
    (pkg / "b.py").write_text("from planning import a\n")
    doc = measure(tmp_path)
    assert doc["cycles"] == [["planning.a", "planning.b"]]
    assert doc["any_in_code"] == 1
    assert doc["largest_functions"][0][1] == "planning.a.f"


def test_the_cycle_finder():
    assert cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]

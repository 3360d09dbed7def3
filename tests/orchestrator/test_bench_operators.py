"""``uavplan bench operators`` on the tiny scenario: situations, counts and the JSON it prints."""

import json

from benchmarks import operators

_NAMES = ("PFFR", "PTDR", "PTDR2", "SRDR", "ATES", "CALT:fr", "CALT:dr", "CALT:final", "PTFP",
          "RIDR")


def test_every_operator_gets_its_situations_and_counts_add_up():
    out = operators.run(scenarios=("scenarios/tiny.yaml",), per_operator=3, max_flights=60)
    ops = out["operators"]
    assert set(ops) == {*_NAMES, "CALT"}
    for name in _NAMES:
        c = ops[name]
        assert c["situations"] == (1 if name.startswith("CALT") else 3), name
        assert c["situations"] >= c["changed"] >= c["improved"] >= 0
        assert c["improved_fraction"] == c["improved"] / c["situations"]
        assert c["meets_target"] == (c["improved_fraction"] >= out["target_improved_fraction"])
        assert c["changed"] >= c["reference_improved"] >= 0  # by the rule that picks the plan
        assert c["reference_fraction"] == c["reference_improved"] / c["situations"]
    assert ops["CALT"]["situations"] == sum(ops[f"CALT:{f}"]["situations"]
                                            for f in ("fr", "dr", "final"))
    for name in ("PFFR", "RIDR"):  # the stricter second count
        assert 0 <= ops[name]["also_improved"] <= ops[name]["changed"]
    assert "also_improved" not in ops["PTDR"]
    assert ops["CALT"]["reference_improved"] == sum(ops[f"CALT:{f}"]["reference_improved"]
                                                    for f in ("fr", "dr", "final"))
    assert out["flights"] <= 60
    json.dumps(out)  # printable as JSON


def test_main_prints_json(capsys):
    assert operators.main(["--per-operator", "1", "--scenarios", "scenarios/tiny.yaml",
                           "--max-flights", "20"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["benchmark"] == "operators" and out["situations_per_operator"] == 1

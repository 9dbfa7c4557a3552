"""The reproduce experiments' table builders (deepig.experiments), on a few episodes."""

from __future__ import annotations

import json

import deepig.experiments as experiments


def test_scalability_reports_every_shield_mode(tmp_path) -> None:
    """Experiment 4 has, for N >= 2, the plain, sampled, intent-shield and decentralised
    shield rows, the network trained through the shield in both ways, and saves JSON
    whose shielded entries say which rule they used."""
    text = experiments.scalability(tmp_path, episodes=3)
    rows = [line for line in text.splitlines() if line.startswith("| ")]
    modes = {(line.split("|")[1].strip(), line.split("|")[2].strip()) for line in rows[2:]}
    for n in ("2", "3", "4"):
        for mode in ("greedy", "sampled", "greedy + shield", "greedy + decentralised shield"):
            assert (n, mode) in modes, (n, mode)
    assert ("4", "trained through the shield, greedy + decentralised shield") in modes
    assert "- greedy + decentralised shield actions: AUC falls with every added robot" in text
    saved = json.loads((tmp_path / "scalability_n4.json").read_text())
    infos = {m["name"]: m.get("info", {}) for m in saved["methods"]}
    assert infos["DeepIG + shield (positions)"]["shield_rule"] == "positions"
    assert infos["DeepIG + shield"]["shield_rule"] == "intent"
    assert not infos["DeepIG"]["shield"]

"""``python -m hrc_sim.compare``: results side by side on one protocol (issue 29 §3).

Two results of ``python -m hrc_sim.evaluate`` on the same data are tabled and drawn; a result
on other data (another fingerprint) is refused in one line naming the field, and with
``--allow-mismatch`` tabled with the difference marked.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hrc_sim.app.compare import CONTACTS, main
from hrc_sim.app.evaluate import main as evaluate


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict[str, Path]:
    """reactive and oracle on two short sessions of the test partner p6."""
    from hrc_sim.human.mocap import default_dataset
    from hrc_sim.human.mocap.generator import GeneratorConfig

    tmp = tmp_path_factory.mktemp("results")
    data = default_dataset(sessions=2, seed=0, cache_dir=tmp / "data", workers=1,
                           config=GeneratorConfig(second_box_prob=0.0, max_bubbles=1,
                                                  partners=("p6",)))
    out = {}
    for policy in ("reactive", "oracle"):
        out[policy] = tmp / f"{policy}.json"
        assert evaluate(["--policy", policy, "--data", str(data), "--split", "test",
                         "--out", str(out[policy]), "--no-progress"]) == 0
    other = json.loads(out["oracle"].read_text())
    other["protocol"]["data"]["fingerprint"] = "0123456789abcdef"  # other sessions' bytes
    other["mode"] = other["protocol"]["mode"] = "physics"
    other["safety"] = {"summary": {"policy": {"episodes": 3, "contacts": 2,
                                              "person_into_still_robot": 1,
                                              "episodes_with_contact": 1}}}
    out["other"] = tmp / "other.json"
    out["other"].write_text(json.dumps(other))
    return out


def test_two_results_side_by_side(results, tmp_path, capsys):
    fig, md = tmp_path / "c.png", tmp_path / "c.md"
    code = main([str(results["reactive"]), str(results["oracle"]), "--figure", str(fig),
                 "--markdown", str(md)])
    out = capsys.readouterr().out
    assert code == 0
    oracle = json.loads(results["oracle"].read_text())
    rows = [line for line in out.splitlines() if line.startswith("| ") and "---" not in line]
    assert rows[0].startswith("| result | policy | split | mode | all phases [s] | box |")
    assert rows[1].startswith("| reactive | `reactive` | test | fast | +0.00 ± 0.00 |")
    assert rows[2].startswith(f"| oracle | `oracle` | test | fast | "
                              f"{oracle['mean_reward_s']:+.2f} ± {oracle['ci95_s']:.2f} |")
    assert rows[1].endswith("| same |") and rows[2].endswith("| same |")
    assert "contacts" not in rows[0]  # fast mode: no contacts column
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and md.read_text() == out
    assert not list(tmp_path.glob(".*"))  # no temporary file left


def test_other_data_are_refused_in_one_line(results, tmp_path, capsys):
    fig = tmp_path / "c.png"
    code = main([str(results["oracle"]), str(results["other"]), "--figure", str(fig)])
    err = capsys.readouterr().err.strip()
    assert code == 1 and "\n" not in err and not fig.exists()
    assert err.startswith("error: protocols differ in data.fingerprint: "), err
    assert f"{results['other']} has 0123456789abcdef" in err and "--allow-mismatch" in err


def test_allowed_mismatch_is_marked(results, tmp_path, capsys):
    fig = tmp_path / "c.png"
    code = main([str(results["oracle"]), str(results["other"]), "--figure", str(fig),
                 "--allow-mismatch", "--labels", "oracle", "elsewhere"])
    out = capsys.readouterr().out
    assert code == 0 and fig.is_file()
    rows = [line for line in out.splitlines() if line.startswith("| ") and "---" not in line]
    assert CONTACTS in rows[0]
    assert rows[2].startswith("| elsewhere |") and "| 2 + 1 (1/3) |" in rows[2]
    assert rows[2].endswith("| **≠ data.fingerprint**; **≠ mode** |"), rows[2]
    assert rows[1].endswith("| - | same |")


def test_a_file_that_is_no_result_is_refused(results, tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"policy": "x"}')
    code = main([str(results["oracle"]), str(bad), "--figure", str(tmp_path / "c.png")])
    err = capsys.readouterr().err.strip()
    assert code == 1 and err.startswith(f"error: {bad}: not an evaluation result"), err

"""gonio.measure, gonio.sweep and gonio.design (issue 29 item 4) against the CLI's --json: the
same dictionaries. Small runs of thin-film-310.5 (cheap, deterministic for a fixed seed)."""
import json

import pytest

import gonio
from conftest import gonio_cli, gonio_json

FIELD = "layers[0].optical_thickness_nm"


@pytest.fixture(scope="module")
def film_db(tmp_path_factory):
    d = tmp_path_factory.mktemp("tools")
    path = d / "film.db"
    r = gonio_cli("run", "thin-film-310.5", "--theta", "20,45,60,85", "--rays", "40", "-o", path,
                  "--quiet")
    assert r.returncode == 0, r.stderr
    return path


def test_measure_is_the_clis_json(film_db):
    py = gonio.measure(film_db, samples=4096)
    cli = gonio_json("measure", film_db, "--samples", "4096")
    assert py == cli
    assert set(py["gloss"]) == {"20", "60", "85"}
    assert len(py["multiangle"]["lab"]) == len(py["multiangle"]["aspecular_deg"]) == 6
    assert gonio.measure(film_db, only=["gloss"], samples=4096) == gonio_json(
        "measure", film_db, "--only", "gloss", "--samples", "4096")


def test_sweep_is_the_clis_json(tmp_path):
    py = gonio.sweep("thin-film-310.5", {FIELD: [250, 310.5]}, tmp_path / "py", theta=[45],
                     rays=40, threads=2)
    cli = gonio_json("sweep", "thin-film-310.5", "--set", f"{FIELD}=250,310.5", "--theta", "45",
                     "--rays", "40", "--threads", "2", "-o", tmp_path / "cli", "--quiet")
    assert len(py["runs"]) == 2
    for p, c in zip(py["runs"], cli["runs"]):
        assert p["database"].startswith(str(tmp_path / "py"))
        p.pop("database")
        c.pop("database")
    assert py == cli
    assert [r["value"] for r in py["runs"]] == [250, 310.5]
    assert py["runs"][0]["measure"]["multiangle"]["lab"] != py["runs"][1]["measure"]["multiangle"]["lab"]


def test_design_is_the_clis_json(film_db, tmp_path):
    target = gonio.measure(film_db)
    args = dict(vary={FIELD: (250, 400)}, target=target, rays=40, grid=5, max_local=8, threads=2)
    py = gonio.design("thin-film-310.5", **args)
    (tmp_path / "target.json").write_text(json.dumps(target))
    cli = gonio_json("design", "thin-film-310.5", "--vary", f"{FIELD}=250:400", "--target",
                     "@" + str(tmp_path / "target.json"), "--rays", "40", "--grid", "5",
                     "--max-local", "8", "--threads", "2")
    assert py == cli
    assert abs(py["values"][FIELD] - 310.5) < 3
    assert py["evaluations"] == len(py["path"]) <= 13
    # A Material object works as a preset name does.
    assert gonio.design(gonio.Material.preset("thin-film-310.5"), **args) == py


def test_bad_input_raises_value_error(film_db):
    with pytest.raises(ValueError, match="target: unknown key 'glos'"):
        gonio.design("thin-film-310.5", {FIELD: (250, 400)}, target={"glos": {"20": 1}})
    with pytest.raises(ValueError, match="empty range"):
        gonio.design("thin-film-310.5", {FIELD: (400, 250)}, target_db=film_db)
    with pytest.raises(ValueError, match="nearest"):
        gonio.sweep("thin-film-310.5", {"layers[0].optical_thicknes_nm": [1]}, "unused")

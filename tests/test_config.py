"""The TOML run config: paper defaults, round trip, one-line errors for bad configs."""

from __future__ import annotations

import pytest
from runtools import REPO, no_traceback, sinternet

from sinternet import cli, physics
from sinternet.config import Config, config_from_dict, load_config, to_toml
from sinternet.errors import UserError


def test_defaults_are_the_papers_case():
    c = Config()
    assert c.packing.preset == "paper500"
    assert c.material.material() == physics.COPPER  # Table 1, T = 1300 K, eta = 0.001
    assert c.material.temperature == 1300.0 and c.material.eta == 0.001
    assert c.run.dt == 1.0 and c.run.integrator == "explicit" and c.run.mass == "auto"


def test_example_config_is_the_defaults():
    example = load_config(REPO / "inputs" / "paper500.toml")
    assert example.as_dict() == config_from_dict({}).as_dict()


def test_round_trip(tmp_path):
    c = config_from_dict(
        {
            "run": {"tend": 5e5, "mass": 2e10, "frames": 50},
            "material": {"eta": 0.0},
            "packing": {"preset": "random50", "seed": 3},
        }
    )
    p = tmp_path / "c.toml"
    p.write_text(to_toml(c, header="test"))
    back = load_config(p)
    assert back.as_dict() == c.as_dict()


def test_resolved_steps():
    c = config_from_dict({"run": {"tend": 1e6, "frames": 200}})
    assert c.run.nsteps == 1_000_000
    assert c.run.resolved_dump_every() == 5000  # 1e6 steps / 200 frames
    assert c.run.resolved_progress_every() == 10000
    assert c.run.resolved_restart_every() % c.run.resolved_progress_every() == 0


def test_data_path_is_relative_to_the_config(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "x.data").write_text("dummy\n")
    p = tmp_path / "sub" / "c.toml"
    p.write_text('[packing]\ndata = "x.data"\n')
    assert load_config(p).data_path() == (tmp_path / "sub" / "x.data").resolve()


BAD = [
    ("[run]\ndtt = 1.0\n", "unknown key 'dtt' in [run] (did you mean 'dt'?)"),
    ("[runn]\ndt = 1.0\n", "unknown table or key 'runn' (did you mean 'run'?)"),
    ("dt = 1.0\n", "did you mean [run] dt"),
    ('[run]\ndt = "one"\n', "run.dt must be a number, not a string"),
    ("[run]\nframes = 2.5\n", "run.frames must be an integer"),
    ("[run]\ndt = -1.0\n", "run.dt must be positive"),
    ("[run]\ntend = 0.0\n", "run.tend must be positive"),
    ('[run]\nmass = "heavy"\n', 'run.mass must be a number (kg) or "auto"'),
    ("[run]\nmass = -3.0\n", "run.mass must be positive"),
    ('[run]\nintegrator = "overdamp"\n', "did you mean 'overdamped'?"),
    ("[run]\nsafety = 2.0\n", "run.safety must be in (0, 1]"),
    ('[packing]\ndata = "missing.data"\n', "packing.data file not found"),
    ('[packing]\npreset = "paper50"\n', "did you mean 'paper500'?"),
    ("[material]\ntemperature = true\n", "material.temperature must be a number, not a boolean"),
    ("[run\n", "not valid TOML"),
]


@pytest.mark.parametrize("text,message", BAD)
def test_bad_config_is_one_line_error(tmp_path, capsys, text, message):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(UserError, match=None) as exc:
        load_config(p)
    assert message in str(exc.value)
    assert "\n" not in str(exc.value)
    # the command line: one line on stderr, exit status 2, no traceback
    rc = cli.main(["run", str(p), "--output", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.startswith("sinternet: error: ") and err.count("\n") == 1 and message in err
    assert not (tmp_path / "out").exists()


def test_bad_config_exit_status_of_the_command(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[run]\ndt = -1.0\n")
    proc = sinternet("run", p, "--output", tmp_path / "out", check=False)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "sinternet: error: config: run.dt must be positive, not -1.0"
    ]
    assert no_traceback(proc.stderr)


def test_missing_config_file(tmp_path, capsys):
    assert cli.main(["run", str(tmp_path / "nope.toml"), "--output", str(tmp_path)]) == 2
    assert "config file not found" in capsys.readouterr().err


def test_od_adaptive_limit_is_the_fix_rule():
    """One limit on adaptive: the fix's 1/(1 + growth) at in.sinter's growth (the fix's default)."""
    import pytest

    from sinternet.config import OD_ADAPTIVE_LIMIT, config_from_dict
    from sinternet.errors import UserError

    assert OD_ADAPTIVE_LIMIT == pytest.approx(1 / 2.2)
    config_from_dict({"run": {"integrator": "overdamped", "od_adaptive": 0.45}}, check_files=False)
    with pytest.raises(UserError, match="od_adaptive must be below 1/\\(1 \\+ growth\\)"):
        config_from_dict(
            {"run": {"integrator": "overdamped", "od_adaptive": 0.46}}, check_files=False
        )


def test_od_check_values():
    cfg = config_from_dict({"run": {"integrator": "overdamped"}}, check_files=False)
    assert cfg.run.od_check == "warn"
    with pytest.raises(UserError, match="run.od_check must be one of warn, off"):
        config_from_dict({"run": {"od_check": "yes"}}, check_files=False)


@pytest.mark.parametrize(
    "key,values,default,bad",
    [
        ("od_events", {"step", "implicit"}, "step", "local"),
        ("od_precond", {"globalmass", "factor"}, "globalmass", "lu"),
    ],
)
def test_od_choice_values(key, values, default, bad):
    from sinternet import config
    from sinternet.errors import UserError

    choices = {"od_events": config.OD_EVENTS, "od_precond": config.OD_PRECONDS}[key]
    assert set(choices) == values
    cfg = config.config_from_dict({"run": {"integrator": "overdamped"}}, check_files=False)
    assert getattr(cfg.run, key) == default
    listed = ", ".join(choices)
    with pytest.raises(UserError, match=f"run.{key} must be one of {listed}"):
        config.config_from_dict({"run": {"integrator": "overdamped", key: bad}}, check_files=False)

"""gearml._app: one config tree per app. Every real config composes (every group option and
experiment of every app); another app's group option is refused naming that app, on the
command line with exit code 2; each app's --help lists its own groups and no other's. And the
plumbing every command shares, run in process (the job gets the plain config; config errors
exit 2)."""

import subprocess
import sys
from pathlib import Path

import pytest

from gearml._app import (CONF_DIR, EXIT_CONFIG_ERROR, OtherAppConfigError, UnknownKeyError, apps, check_keys,
                         check_overrides, compose_config, config_groups, run_hydra_app)

# conf/<app>/: its config groups (data, logger and hydra are linked from conf/shared)
GROUPS = {
    "detectability": {"data"},
    "evaluate": {"data", "logger", "recordings"},
    "generate": {"dynamics", "errors", "executor", "experiment", "faults", "gear", "operating", "sensor"},
    "predict": set(),
    "rig": {"logger"},
    "train": {"data", "executor", "experiment", "features", "logger", "model", "trainer"},
}
OPTIONS = [(app, f"{g}={o}") for app in GROUPS for g, opts in config_groups(app).items() for o in opts]


def test_each_app_has_its_own_tree_with_its_own_groups():
    assert apps() == sorted(GROUPS)
    assert {app: set(config_groups(app)) for app in GROUPS} == GROUPS


def test_shared_groups_are_linked_from_conf_shared_not_copied():
    for link in (p for app in GROUPS for p in (CONF_DIR / app).iterdir() if p.is_symlink()):
        assert link.resolve() == CONF_DIR / "shared" / link.name, link
    texts = [p.read_text() for p in CONF_DIR.rglob("*.yaml") if not any(q.is_symlink() for q in p.parents)]
    assert len(texts) == len(set(texts))


@pytest.mark.parametrize("app", sorted(GROUPS))
def test_defaults_compose(app):
    cfg = compose_config(app)
    assert cfg and "hydra" not in cfg


@pytest.mark.parametrize("app,override", OPTIONS, ids=[f"{a}:{o}" for a, o in OPTIONS])
def test_every_group_option_and_experiment_composes(app, override):
    compose_config(app, [override])


def test_evaluate_recordings_replace_the_generated_dataset():
    assert set(compose_config("evaluate")["data"]) == {"dataset", "split"}
    data = compose_config("evaluate", ["recordings=phm2023", "data.root=/r"])["data"]
    assert data["layout"] == "phm2023" and data["root"] == "/r" and "dataset" not in data


def test_every_option_of_another_app_is_refused_naming_that_app():
    for app in GROUPS:
        own = config_groups(app)
        for owner in GROUPS:
            for group, options in config_groups(owner).items():
                for option in set(options) - set(own.get(group, ())):
                    with pytest.raises(OtherAppConfigError,
                                       match=rf"{group}={option} belongs to .*gearml\.{owner} "
                                             rf"\(conf/{owner}/{group}/{option}\.yaml"):
                        check_overrides(app, [f"{group}={option}"])


def test_the_message_names_the_owner_and_this_apps_options():
    def message(app, override):
        with pytest.raises(OtherAppConfigError) as e:
            compose_config(app, [override])
        return str(e.value)
    assert message("train", "experiment=ci") == (
        "experiment=ci belongs to gearml.generate (conf/generate/experiment/ci.yaml); "
        "gearml.train's experiments: demo_units, demo_units_cnn, fleet, train_ci, tsa_cnn")
    assert message("train", "data=phm2023") == (
        "data=phm2023 belongs to gearml.evaluate (conf/evaluate/recordings/phm2023.yaml: "
        "recordings=phm2023); gearml.train's data options: demo, demo_units, fleet, paper_full")
    assert message("rig", "+gear=seed_30_90").startswith("gear=seed_30_90 belongs to gearml.generate")
    assert message("rig", "data=demo").endswith("gearml.rig has no data group (its groups: logger)")
    assert message("train", "model=hgb,nope") == (
        "model=nope is no option of any app; gearml.train's model options: cnn, hgb, lightgbm, xgboost")


def test_other_overrides_are_left_to_hydra():
    check_overrides("train", ["seed=1", "data.dataset=/x", "+model.extra=1", "model=hgb,cnn",
                              "experiment=null", "hydra.run.dir=x", "model=choice(hgb,cnn)", "~logger"])
    check_overrides("rig", ["models=[hgb]", "experiments=[indicators]", "data.channel=a2"])


@pytest.mark.slow   # a command run (4 s); check_overrides is tested in process
def test_cli_refuses_another_apps_experiment_with_exit_code_2(tmp_path):
    r = subprocess.run([sys.executable, "-m", "gearml.train", "experiment=ci"],
                       capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "error: experiment=ci belongs to gearml.generate (conf/generate/experiment/ci.yaml)" in r.stderr
    assert not (tmp_path / "outputs").exists()


# a mistyped key of each app and the key it names (Hydra alone: "To append to your config use
# +channel.acceleration=...", exit 1)
TYPOS = {
    "detectability": ("max_recording=3", "max_recordings"),
    "evaluate": ("trainer.njobs=1", "trainer.n_jobs"),
    "generate": ("sensor.snr=3", "sensor.snr_db"),
    "predict": ("channel.acceleration=a1", "channels.acceleration"),
    "rig": ("data.chanel=a2", "data.channel"),
    "train": ("model.learning_rat=0.1", "model.learning_rate"),
}


def test_every_app_has_a_typo_case():
    assert set(TYPOS) == set(GROUPS)


@pytest.mark.parametrize("app", sorted(TYPOS))
def test_a_mistyped_key_is_refused_naming_the_closest_key(app):
    typo, meant = TYPOS[app]
    compose_config(app, [f"{meant}={typo.split('=')[1]}"])          # the key meant is real
    with pytest.raises(UnknownKeyError, match=rf"^{typo.replace('.', '[.]')}: gearml\.{app} has no key "
                                              rf"'{typo.split('=')[0]}'.*; did you mean {meant}\?$"):
        compose_config(app, [typo])


def test_key_checks_follow_the_group_choices_and_leave_hydra_its_own():
    with pytest.raises(UnknownKeyError, match=r"model.epoch=3: gearml.train has no key 'model.epoch' "
                                              r"\(with model=cnn\); did you mean model.epochs\?"):
        check_keys("train", ["model=cnn", "model.epoch=3"])
    # a sweep: the key must exist for every job (hgb has no epochs)
    with pytest.raises(UnknownKeyError, match=r"\(with model=hgb\)"):
        check_keys("train", ["model=hgb,cnn", "model.epochs=3"])
    check_keys("train", ["model=cnn", "model.epochs=3", "data_root=/x", "~logger", "+model.extra=1",
                         "hydra.run.dir=x", "experiment=train_ci"])
    check_keys("generate", ["operating.speeds_rpm.0=1", "sensor.snr_db=3", "seed=1,2"])
    with pytest.raises(UnknownKeyError, match="its top-level keys: "):
        check_keys("predict", ["zzzzzz=1"])


_TYPO = """
import sys
from gearml._app import run_hydra_app
app, sys.argv = sys.argv[1], [sys.argv[1], *sys.argv[2:]]
run_hydra_app(app, lambda cfg: print("ran"), ())
"""


@pytest.mark.slow   # six command starts (about 3 s each on 2 cores); check_keys is tested in process
@pytest.mark.parametrize("app", sorted(TYPOS))
def test_cli_mistyped_key_exits_2_naming_the_key(app, tmp_path):
    typo, meant = TYPOS[app]
    r = subprocess.run([sys.executable, "-c", _TYPO, app, typo], capture_output=True, text=True, cwd=tmp_path,
                       timeout=120)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert r.stderr.startswith(f"error: {typo}: gearml.{app} has no key") and f"did you mean {meant}?" in r.stderr
    assert "ran" not in r.stdout and "To append to your config" not in r.stderr
    assert not any(tmp_path.iterdir())                       # refused before any run folder


_HELP = """
import sys
from gearml._app import run_hydra_app
for app in sys.argv[1:]:
    print("@@", app)
    sys.argv = [app, "--help"]
    try:
        run_hydra_app(app, None, ())
    except SystemExit as e:
        assert e.code == 0, (app, e.code)
"""


@pytest.mark.slow   # six command runs (2 s); config_groups is checked in process above
def test_help_lists_the_apps_own_groups_only(tmp_path):
    r = subprocess.run([sys.executable, "-c", _HELP, *GROUPS], capture_output=True, text=True,
                       cwd=tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr
    for block in r.stdout.split("@@ ")[1:]:
        app, text = block.split("\n", 1)
        assert f"python -m gearml.{app}" in text
        listed = {}
        if "== Config groups ==" in text:
            section = text.split("== Config groups ==\n")[1].split("== Config (defaults) ==")[0]
            listed = {g: o.split(", ") for g, o in (line.split(": ") for line in section.split("\n") if line)}
        assert listed == config_groups(app), app


# --- the plumbing every command shares, in process ---------------------------------------

def _run(monkeypatch, tmp_path, config_name, job, errors, *overrides):
    monkeypatch.chdir(tmp_path)                 # Hydra's run folder lands here
    monkeypatch.setattr(sys, "argv", [f"gearml.{config_name}", *overrides])
    run_hydra_app(config_name, job, errors)


def test_the_job_gets_the_plain_resolved_config_and_its_context(monkeypatch, tmp_path):
    seen = {}
    _run(monkeypatch, tmp_path, "generate", seen.update, (ValueError,), "experiment=ci", "seed=7",
         f"data_root={tmp_path}")
    assert type(seen["sensor"]) is dict and seen["seed"] == 7 and seen["name"] == "ci"
    assert seen["_cwd"] == str(tmp_path)
    assert seen["_overrides"] == ["experiment=ci", "seed=7", f"data_root={tmp_path}"]
    assert seen["_hydra_dir"] and (tmp_path / seen["_hydra_dir"] / "overrides.yaml").is_file()
    # run folders live under data_root/hydra/<app>/, never in an outputs/ of the working directory
    assert Path(seen["_hydra_dir"]).is_relative_to(tmp_path / "hydra" / "generate")
    assert not (tmp_path / "outputs").exists()


def test_run_folders_default_to_data_hydra(monkeypatch, tmp_path):
    seen = {}
    _run(monkeypatch, tmp_path, "predict", seen.update, (ValueError,), "input=x")
    assert Path(seen["_hydra_dir"]).resolve().is_relative_to(tmp_path / "data" / "hydra" / "predict")


def test_a_config_error_exits_2_with_its_message(monkeypatch, tmp_path, capsys):
    def job(cfg):
        raise KeyError(f"seed = {cfg['seed']}: bad")
    with pytest.raises(SystemExit) as e:
        _run(monkeypatch, tmp_path, "generate", job, (KeyError,), "seed=3")
    assert e.value.code == EXIT_CONFIG_ERROR == 2
    assert capsys.readouterr().err.strip() == "error: 'seed = 3: bad'"
    # any other exception is a bug: Hydra reports it and exits 1, not 2
    with pytest.raises(SystemExit) as e:
        _run(monkeypatch, tmp_path, "generate", lambda cfg: 1 / 0, (KeyError,))
    assert e.value.code == 1 and "ZeroDivisionError" in capsys.readouterr().err


def test_generate_refuses_a_bad_setting_before_any_work(monkeypatch, tmp_path, capsys):
    """The generate command's own error mapping, in process (its CLI test runs it)."""
    from gearml.datasets.design import ConfigError
    from gearml.datasets.generation import generate
    with pytest.raises(SystemExit) as e:
        _run(monkeypatch, tmp_path, "generate", lambda c: generate(c, show_progress=False), (ConfigError,),
             "experiment=ci", f"data_root={tmp_path}", "gear.preset=unknown_pair")
    assert e.value.code == 2 and "gear.preset = 'unknown_pair'" in capsys.readouterr().err
    assert not (tmp_path / "datasets").exists()

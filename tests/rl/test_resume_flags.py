"""A resume takes the command that started the run: every flag equal to the run's is accepted,
every flag that differs is refused in one line naming it and both values; --samples may grow."""

import shutil

import pytest
import yaml

from padl.cli import main
from padl.control.play import default_policies_dir
from padl.errors import PadlError
from padl.motion.dataset import default_dataset_dir
from padl.rl.launch import TrainRequest, resolve_request

START = ["--recipe", "location", "--preset", "cpu", "--num-envs", "2", "--seed", "3", "--samples", "64",
         "--set", "ppo.horizon=8", "--set", "ppo.minibatches=2"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("resume")
    data, out, init = root / "data", root / "run", default_policies_dir() / "skill"
    shutil.copytree(default_dataset_dir(), data)
    assert main(["train", *START, "--init", str(init), "--dataset", str(data), "--out", str(out), "--json"]) == 0
    return out, init, data


def _req(run, **flags) -> TrainRequest:
    out, _, _ = run
    return TrainRequest(out=out, resume=True, samples=flags.pop("samples", 128), **flags)


def test_the_run_records_what_it_started_from(run):
    out, init, data = run
    sources = yaml.safe_load((out / "config.yaml").read_text())["sources"]
    assert sources == {"init": str(init.resolve()), "dataset": str(data.resolve()), "embedding": None}


def test_the_starting_command_with_resume_added_is_accepted(run, capsys):
    out, init, data = run
    assert main(["train", *START[:-6], "--samples", "96", "--set", "ppo.horizon=8", "--set", "ppo.minibatches=2",
                 "--init", str(init), "--dataset", str(data), "--out", str(out), "--resume", "--json"]) == 0
    assert '"samples": 96' in capsys.readouterr().out


@pytest.mark.parametrize("flags, same", [
    ({"recipe": "location"}, True), ({"recipe": "strike"}, False),
    ({"preset": "cpu"}, True), ({"preset": "paper"}, False),
    ({"overrides": ["ppo.horizon=8"]}, True), ({"overrides": ["ppo.horizon=16"]}, False),
    ({"task": "location"}, True), ({"task": "strike"}, False),
    ({"num_envs": 2}, True), ({"num_envs": 16}, False),
    ({"seed": 3}, True), ({"seed": 5}, False),
])
def test_each_config_flag_is_accepted_when_equal_and_refused_when_not(run, flags, same):
    req = _req(run, **flags)
    if flags.get("recipe") == "location" or flags.get("preset") == "cpu":
        req.overrides = ["ppo.horizon=8", "ppo.minibatches=2"]
        req.num_envs, req.seed = 2, 3
        if "preset" in flags:
            req.recipe = "location"
    if same:
        assert resolve_request(req).samples == 128
        return
    with pytest.raises(PadlError) as err:
        resolve_request(req)
    text = str(err.value)
    assert "keeps its settings" in text and "\n" not in text
    flag, value = next(iter(flags.items()))
    named = {"recipe": "--recipe strike", "preset": "--preset paper", "overrides": "--set ppo.horizon=16",
             "task": "--task strike", "num_envs": "--num-envs 16", "seed": "--seed 5"}[flag]
    assert text.startswith(named)


@pytest.mark.parametrize("name", ["init", "dataset", "embedding"])
def test_each_source_flag_is_accepted_when_equal_and_refused_when_not(run, tmp_path, name):
    out, init, data = run
    equal = {"init": init, "dataset": data, "embedding": None}[name]
    if equal is not None:
        assert resolve_request(_req(run, **{name: equal})).samples == 128
    with pytest.raises(PadlError, match=f"--{name} .* differs from the run's {name}"):
        resolve_request(_req(run, **{name: tmp_path / "elsewhere"}))


def test_the_runs_own_dataset_is_used_when_the_resume_names_none(run):
    _, _, data = run
    req = _req(run)
    resolve_request(req)
    assert req.dataset.resolve() == data.resolve()


def test_samples_may_grow_and_nothing_else(run):
    with pytest.raises(PadlError, match="already holds"):
        resolve_request(_req(run, samples=32))
    assert resolve_request(_req(run, samples=10_000)).samples == 10_000


def test_init_from_a_slim_export_says_in_one_line_what_starts_fresh(tmp_path, capsys):
    init = default_policies_dir() / "location"  # a slim export: policy and normaliser only
    assert main(["train", "--recipe", "strike", "--num-envs", "2", "--samples", "16", "--set", "ppo.horizon=8",
                 "--set", "ppo.minibatches=2", "--init", str(init), "--out", str(tmp_path / "run"), "--json"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("padl train:")]
    assert lines == [f"padl train: {init} holds no value network or discriminator; "
                     "the value network and the discriminator start fresh"]

# ginnet.train: the CLI's training run from Python, with a per-epoch callback that may stop it, Ctrl-C, and
# the same run directory as `grasp train` for the same config and seed.
import json
import os
import pathlib
import signal
import subprocess
import sys
import textwrap

import pytest

import ginnet
from conftest import GRASP, SOURCE, run_grasp


def config(root, epochs=4):
    """A small GI-NNet config on a synthetic folder: a few seconds an epoch."""
    return {"model": {"arch": "ginnet", "channel_size": 8},
            "data": {"root": str(root), "dataset": "synthetic", "split": "seq:0.75", "val_fraction": 0.2},
            "augment": {"preset": "none"},
            "train": {"epochs": epochs, "batch_size": 4, "steps_per_epoch": 6, "seed": 3, "threads": 1},
            "optim": {"name": "adam", "lr": 0.002},
            "loss": {"kind": "smooth_l1", "grasp_pixel_weight": 5}}


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    root = tmp_path_factory.mktemp("synth")
    run_grasp("synth", "--out", root, "--n", "24", "--seed", "5")
    return root


def losses_of(run):
    """metrics.csv without its two timing columns (images_per_s, seconds)."""
    return [",".join(line.split(",")[:-2]) for line in (pathlib.Path(run) / "metrics.csv").read_text().splitlines()]


def test_the_callback_sees_each_epoch_with_the_metrics_csv_columns_and_the_loss_falls(tmp_path, scenes):
    seen = []
    summary = ginnet.train(config(scenes), tmp_path / "run", on_epoch=lambda m: seen.append(dict(m)))
    assert [m["epoch"] for m in seen] == [1, 2, 3, 4]
    header = (tmp_path / "run" / "metrics.csv").read_text().splitlines()[0].split(",")
    assert [k for k in seen[0] if k != "best"] == header
    assert seen[-1]["loss"] < seen[0]["loss"]
    assert summary["epochs_done"] == 4 and not summary["interrupted"]
    assert summary["test_images"] == 6 and summary["test_correct"] is not None
    assert (tmp_path / "run" / "test_eval.json").is_file()
    assert summary["best_epoch"] == next(m["epoch"] for m in reversed(seen) if m["best"])


def test_false_stops_the_run_and_resume_continues_it_exactly(tmp_path, scenes):
    straight = ginnet.train(config(scenes), tmp_path / "straight")
    assert straight["epochs_done"] == 4
    seen = []

    def stop_after_two(m):
        seen.append(m["epoch"])
        return m["epoch"] < 2

    stopped = ginnet.train(config(scenes), tmp_path / "stopped", on_epoch=stop_after_two)
    assert seen == [1, 2]
    assert stopped["interrupted"] and stopped["epochs_done"] == 2
    assert (tmp_path / "stopped" / "checkpoints" / "last.safetensors").is_file()
    assert not (tmp_path / "stopped" / "test_eval.json").exists()
    resumed = ginnet.train(None, tmp_path / "stopped", resume=True)
    assert resumed["epochs_done"] == 4 and not resumed["interrupted"]
    assert losses_of(tmp_path / "stopped") == losses_of(tmp_path / "straight")


def test_an_exception_in_the_callback_stops_the_run_and_propagates(tmp_path, scenes):
    def fail(m):
        raise ZeroDivisionError("from the callback")

    with pytest.raises(ZeroDivisionError, match="from the callback"):
        ginnet.train(config(scenes), tmp_path / "run", on_epoch=fail)
    assert (tmp_path / "run" / "checkpoints" / "last.safetensors").is_file()
    again = ginnet.train(None, tmp_path / "run", resume=True, overrides={"train.epochs": 2})
    assert again["epochs_done"] == 2


def test_the_run_directory_equals_the_cli_one(tmp_path, scenes):
    yaml = tmp_path / "tiny.yaml"
    yaml.write_text(json.dumps(config(scenes, epochs=2)))  # JSON is YAML
    run_grasp("train", yaml, "--out", tmp_path / "cli", "--quiet", "--set", "train.seed=4")
    ginnet.train(yaml, tmp_path / "py", {"train.seed": 4})
    assert losses_of(tmp_path / "py") == losses_of(tmp_path / "cli")
    for f in ("config.yaml", "split.txt", "val_ids.txt"):
        assert (tmp_path / "py" / f).read_text() == (tmp_path / "cli" / f).read_text(), f
    py_eval, cli_eval = (json.loads((tmp_path / r / "test_eval.json").read_text()) for r in ("py", "cli"))
    assert [i["success"] for i in py_eval["per_image"]] == [i["success"] for i in cli_eval["per_image"]]


def test_ctrl_c_stops_at_the_next_step_with_the_state_saved_then_raises_keyboard_interrupt(tmp_path, scenes):
    script = textwrap.dedent(f"""
        import json, sys, ginnet
        cfg = json.loads({json.dumps(config(scenes, epochs=50))!r})
        def on_epoch(m):
            print("epoch", m["epoch"], flush=True)
        try:
            ginnet.train(cfg, {str(tmp_path / "run")!r}, on_epoch=on_epoch)
        except KeyboardInterrupt:
            print("KeyboardInterrupt", flush=True)
            sys.exit(7)
        print("finished", flush=True)
    """)
    env = dict(os.environ)
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=env)
    assert child.stdout.readline().strip() == "epoch 1"  # training is under way
    child.send_signal(signal.SIGINT)
    out, err = child.communicate(timeout=120)
    assert child.returncode == 7, err
    assert out.splitlines()[-1] == "KeyboardInterrupt"
    assert (tmp_path / "run" / "checkpoints" / "last.safetensors").is_file()
    # Stopped early with the state saved: at the next step ("interrupted"), or, when the signal lands while the
    # callback runs, by the KeyboardInterrupt it raises there ("stopped by the caller"). Were signals only seen
    # once train returned, all 50 epochs would have run and been tested.
    log = (tmp_path / "run" / "train.log").read_text()
    assert "interrupted at epoch" in log or "stopped by the caller after epoch" in log, log
    assert not (tmp_path / "run" / "test_eval.json").exists()
    resumed = ginnet.train(None, tmp_path / "run", resume=True, overrides={"train.epochs": 3})
    assert resumed["epochs_done"] == 3 and not resumed["interrupted"]


def test_bad_arguments_are_named(tmp_path, scenes):
    with pytest.raises(FileNotFoundError, match="config"):
        ginnet.train(tmp_path / "nope.yaml", tmp_path / "run")
    with pytest.raises(ValueError, match="resume=True"):
        ginnet.train(None, tmp_path / "run")
    with pytest.raises(ValueError, match="train.epochs"):
        ginnet.train(config(scenes), tmp_path / "run", {"train.epochs": "many"})
    with pytest.raises(ValueError, match="on_epoch: expected a callable"):
        ginnet.train(config(scenes), tmp_path / "run", on_epoch=3)
    with pytest.raises(ValueError, match="tran"):  # an unknown section is named
        ginnet.train({"tran": {}}, tmp_path / "run")
    assert not (tmp_path / "run").exists()  # a failed start leaves nothing behind

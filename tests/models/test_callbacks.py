"""CpuTimeBudget stops a fit after its CPU minutes and keeps counting across a resume."""

from __future__ import annotations

import time

import lightning as L
import pytest
import torch
from torch.utils.data import DataLoader, TensorDataset

from lovmm.models.callbacks import CpuTimeBudget


class Burner(L.LightningModule):
    """A model whose every step burns about 20 ms of CPU."""

    def __init__(self) -> None:
        super().__init__()
        self.w = torch.nn.Linear(4, 1)

    def training_step(self, batch, batch_idx):
        t0 = time.process_time()
        while time.process_time() - t0 < 0.02:
            pass
        return self.w(batch[0]).square().mean()

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.01)


def _loader():
    return DataLoader(TensorDataset(torch.randn(64, 4)), batch_size=4)


def _trainer(tmp_path, budget, max_steps):
    return L.Trainer(max_steps=max_steps, callbacks=[budget], logger=False, enable_progress_bar=False,
                     enable_model_summary=False, default_root_dir=tmp_path, accelerator="cpu",
                     enable_checkpointing=False)


def test_budget_stops_the_fit_and_resumes_counting(tmp_path):
    budget = CpuTimeBudget(minutes=0.5 / 60)  # half a CPU second
    trainer = _trainer(tmp_path, budget, max_steps=10_000)
    trainer.fit(Burner(), _loader())
    steps = trainer.global_step
    assert 5 <= steps < 200, steps  # ~25 steps of 20 ms; far below max_steps
    assert budget.elapsed() >= 0.5
    ckpt = tmp_path / "c.ckpt"
    trainer.save_checkpoint(ckpt)
    state = torch.load(ckpt, weights_only=True)["callbacks"]["CpuTimeBudget"]
    assert state["used_s"] >= 0.5 and state["minutes"] == pytest.approx(0.5 / 60)

    # resumed with a budget of one CPU second: it goes on from the half second already used
    again = CpuTimeBudget(minutes=1.0 / 60)
    trainer2 = _trainer(tmp_path, again, max_steps=10_000)
    trainer2.fit(Burner(), _loader(), ckpt_path=ckpt)
    more = trainer2.global_step - steps
    assert 3 <= more < steps * 1.8, (steps, more)  # about as many steps again, not twice as many
    assert again.elapsed() >= 1.0


def test_each_attempt_records_the_cpu_it_ran_on_and_its_share_of_the_budget(tmp_path):
    from lovmm.models.checkpoints import budget_cpus
    from lovmm.models.precision import cpu_label

    budget = CpuTimeBudget(minutes=0.3 / 60)
    trainer = _trainer(tmp_path, budget, max_steps=10_000)
    trainer.fit(Burner(), _loader())
    first = trainer.global_step
    ckpt = tmp_path / "c.ckpt"
    trainer.save_checkpoint(ckpt)
    (att,) = torch.load(ckpt, weights_only=True)["callbacks"]["CpuTimeBudget"]["attempts"]
    assert att["cpu"] == cpu_label() and att["from_step"] == 0 and att["cpu_s"] >= 0.3

    again = CpuTimeBudget(minutes=0.6 / 60)
    trainer2 = _trainer(tmp_path, again, max_steps=10_000)
    trainer2.fit(Burner(), _loader(), ckpt_path=ckpt)
    trainer2.save_checkpoint(tmp_path / "d.ckpt")
    data = torch.load(tmp_path / "d.ckpt", weights_only=True)
    a, b = data["callbacks"]["CpuTimeBudget"]["attempts"]
    assert a == att and b["from_step"] == first and b["cpu_s"] > 0
    assert budget_cpus(data) == {cpu_label(): pytest.approx((a["cpu_s"] + b["cpu_s"]) / 60, abs=0.01)}


def test_a_checkpoint_from_before_attempts_were_kept_says_its_cpu_is_not_recorded():
    from lovmm.models.checkpoints import budget_cpus

    budget = CpuTimeBudget(minutes=10)
    budget.load_state_dict({"used_s": 120.0, "minutes": 10})
    assert budget.attempts == [{"cpu": None, "from_step": 0, "cpu_s": 120.0}]
    assert budget_cpus({"callbacks": {"CpuTimeBudget": {"used_s": 120.0}}}) == {"not recorded": 2.0}
    assert budget_cpus({"callbacks": {}}) == {}


def test_cpu_label_names_family_and_model_beside_the_model_name():
    from lovmm.models.precision import cpu_label

    assert cpu_label({"model": "AMD EPYC", "family": 26, "model_number": 2}) == "AMD EPYC (family 26, model 2)"
    assert cpu_label({"model": "AMD EPYC", "family": None, "model_number": None}) == "AMD EPYC"
    assert cpu_label({"model": None}) == "unknown CPU"


def test_budget_must_be_positive():
    with pytest.raises(ValueError, match="minutes must be > 0"):
        CpuTimeBudget(minutes=0)


class StopAt(L.Callback):
    def __init__(self, step: int) -> None:
        self.step = step

    def on_train_batch_end(self, trainer, *args):
        if trainer.global_step >= self.step:
            trainer.should_stop = True


class Quick(Burner):
    def training_step(self, batch, batch_idx):
        return self.w(batch[0]).square().mean()


def test_a_run_stopped_between_checkpoints_saves_its_final_state_as_last(tmp_path):
    """Lightning alone keeps the step-8 interval checkpoint as last.ckpt of a run stopped at step 10."""
    from lightning.pytorch.callbacks import ModelCheckpoint

    budget = CpuTimeBudget(minutes=60)
    ckpt = ModelCheckpoint(dirpath=tmp_path / "ck", every_n_train_steps=4, save_last=True, save_top_k=-1)
    trainer = L.Trainer(max_steps=10_000, callbacks=[StopAt(10), budget, ckpt], logger=False, enable_progress_bar=False,
                        enable_model_summary=False, default_root_dir=tmp_path, accelerator="cpu")
    trainer.fit(Quick(), _loader())
    assert trainer.global_step == 10
    last = torch.load(tmp_path / "ck" / "last.ckpt", weights_only=True)
    assert last["global_step"] == 10
    assert last["callbacks"]["CpuTimeBudget"]["used_s"] > 0


@pytest.mark.parametrize("final", [True, False])
def test_final_last_checkpoint_keeps_the_state_training_stopped_in(tmp_path, final):
    from lightning.pytorch.callbacks import ModelCheckpoint

    from lovmm.models.callbacks import FinalLastCheckpoint

    cls = FinalLastCheckpoint if final else ModelCheckpoint
    ck = cls(dirpath=tmp_path / "ck", every_n_train_steps=5, save_last=True, save_top_k=-1, filename="step-{step}")
    trainer = L.Trainer(max_steps=100, callbacks=[StopAt(7), ck], logger=False, enable_progress_bar=False,
                        enable_model_summary=False, default_root_dir=tmp_path, accelerator="cpu")
    trainer.fit(Burner(), _loader())
    last = torch.load(tmp_path / "ck" / "last.ckpt", weights_only=True, map_location="cpu")
    # Lightning's own class keeps the step-5 interval state as last.ckpt; ours the step-7 one
    assert last["global_step"] == (7 if final else 5)
    assert len(list((tmp_path / "ck").glob("step-*5.ckpt"))) == 1  # the interval checkpoint is kept either way


def test_lovmm_fit_checkpoints_with_final_last_checkpoint():
    from lovmm.models.cli import _build_cli_class

    cli = _build_cli_class()
    import inspect

    assert "FinalLastCheckpoint" in inspect.getsource(cli.add_arguments_to_parser)

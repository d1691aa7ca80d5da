"""The one task table agrees with the registry, and the eval's task names are decided from it."""

from __future__ import annotations

import subprocess
import sys

import pybullet as p
import pytest

from lovmm.eval.tasks import NAME_INDEX, UnknownTaskError, resolve_tasks, task_kind, task_letter
from lovmm.registry import SCENES, TASKS
from lovmm.sim.ovmm_tasks import OvmmTask
from lovmm.sim.tasks.base import Task
from lovmm.task_table import BY_LETTER, BY_NAME, BY_TABLETOP, TASK_TABLE


def test_table_has_the_sixteen_tasks_once() -> None:
    assert [t.letter for t in TASK_TABLE] == list("ABCDEFGHIJKLMNOP")
    names = [n for t in TASK_TABLE for n in (*t.ovmm_names, t.tabletop)]
    assert len(names) == len(set(names)) == 33  # K has one alias
    assert [t.letter for t in TASK_TABLE if t.seen] == list("ABCDEFGH")
    assert [t.letter for t in TASK_TABLE if t.six_dof] == list("GHOP")
    assert BY_NAME["officeroom-desk-corner-tidy-food"] is BY_LETTER["K"] is BY_TABLETOP["desk-corner-tidy-food"]


def test_table_imports_without_torch_or_pybullet() -> None:
    code = ("import sys, lovmm.task_table; "
            "print(sorted(m for m in ('torch', 'pybullet', 'lovmm.sim') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("spec", TASK_TABLE, ids=lambda t: t.letter)
def test_table_agrees_with_the_registry(spec) -> None:
    for name in spec.ovmm_names:  # the OVMM name and its aliases build the class of this row
        cls = TASKS.get(name)
        assert issubclass(cls, OvmmTask) and cls.spec is spec
    tabletop = TASKS.get(spec.tabletop)
    assert issubclass(tabletop, Task)
    # the tabletop class's arrangement is the table's: one workspace or two, seen or not, 6-DoF or not
    assert (tabletop.place_surface is None) == (spec.place_workspace is None)
    assert tabletop.unseen == (not spec.seen)
    assert (tabletop.tilt_range > 0) == spec.six_dof
    assert spec.scene in SCENES


def test_workspaces_exist_in_their_scenes() -> None:
    for scene in sorted({t.scene for t in TASK_TABLE}):
        cid = p.connect(p.DIRECT)
        try:
            layout = SCENES.build(scene).load(cid)
        finally:
            p.disconnect(cid)
        for spec in (t for t in TASK_TABLE if t.scene == scene):
            assert set(spec.workspaces) <= set(layout.workspaces), (spec.letter, sorted(layout.workspaces))


def test_every_ovmm_class_in_the_registry_is_a_row() -> None:
    ovmm = {n for n, obj in TASKS.items() if isinstance(obj, type) and issubclass(obj, OvmmTask)}
    assert ovmm == {t.name for t in TASK_TABLE}


def test_task_kind_for_every_registered_task() -> None:
    for name, obj in TASKS.items():
        assert isinstance(obj, type) and issubclass(obj, (Task, OvmmTask)), name
        assert task_kind(name) == ("ovmm" if issubclass(obj, OvmmTask) else "tabletop"), name
    assert task_kind("officeroom-desk-corner-tidy-food") == "ovmm"


def test_task_kind_of_tasks_outside_the_paper_reads_the_class(monkeypatch) -> None:
    class HouseTask:
        ovmm = True

    class TableTask(Task):
        pass

    monkeypatch.setitem(TASKS._items, "test-house-task", HouseTask)
    monkeypatch.setitem(TASKS._items, "test-table-task", TableTask)
    assert task_kind("test-house-task") == "ovmm"
    assert task_kind("test-table-task") == "tabletop"
    assert task_letter("test-house-task") is None
    with pytest.raises(UnknownTaskError, match="unknown task 'castle'.*sofa-pack-boxes"):
        task_kind("castle")


def test_resolve_tasks_sets_letters_and_names() -> None:
    assert resolve_tasks("seen") == [BY_LETTER[x].name for x in "ABCDEFGH"]
    assert resolve_tasks("tabletop") == [BY_LETTER[x].tabletop for x in "IJKLMNOP"]
    assert len(resolve_tasks("ovmm,all-tabletop")) == 32
    assert resolve_tasks("Task-k, b ,sofa-pack-boxes,B") == [
        "officeroom-table-corner-tidy-food", "bedroom-sofa-pack-google-group", "sofa-pack-boxes"]
    assert resolve_tasks("officeroom-desk-corner-tidy-food") == ["officeroom-desk-corner-tidy-food"]
    assert task_letter("officeroom-desk-corner-tidy-food") == task_letter("desk-corner-tidy-food") == "K"
    assert NAME_INDEX["basket-pack-shoes"] == (BY_LETTER["J"], "tabletop")
    with pytest.raises(UnknownTaskError, match="unknown task 'castle'; use a task set"):
        resolve_tasks("seen,castle")
    with pytest.raises(UnknownTaskError, match="no task given"):
        resolve_tasks(" , ")

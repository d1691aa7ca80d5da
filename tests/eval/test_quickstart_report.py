"""The quickstart's report folder reads as a page: README.md rendered to HTML, user text escaped.

No simulator and no training: a `Report` is filled by hand the way the stages fill it.
"""

from __future__ import annotations

import argparse
import shlex
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from lovmm import quickstart
from lovmm.eval import plots
from lovmm.quickstart import Report, markdown_to_html, wrap_command, write_report

INSTRUCTION = "put the <script>alert('x')</script> *red* block [here](javascript:alert(1)) & in the `bowl`"
TABLE = """### Task success rate by task (TSR %)

| Method | sofa-pack-boxes | carpet-bed-put-block-in-bowl | Average |
|:---|:---:|:---:|:---:|
| LOVMM (tiny) (n=10) [10 ep] | **57.6** | 40.0 | **48.8** |
| untrained (n=0) [10 ep] | 0.0 | – | 0.0 |

Mean TSR (%) over the test episodes of each task; [k ep] = episodes per task.
"""


class Page(HTMLParser):
    """The elements of a page (tag, attributes, text inside) and its visible text."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.elements: list[dict] = []
        self.open: list[dict] = []
        self.text: list[str] = []

    def handle_starttag(self, tag, attrs):
        el = {"tag": tag, "attrs": dict(attrs), "text": ""}
        self.elements.append(el)
        if tag not in ("img", "meta", "br", "hr"):
            self.open.append(el)

    def handle_endtag(self, tag):
        while self.open:
            if self.open.pop()["tag"] == tag:
                break

    def handle_data(self, data):
        for el in self.open:
            el["text"] += data
        if not any(el["tag"] in ("style", "title") for el in self.open):
            self.text.append(data)

    def tags(self, tag: str) -> list[dict]:
        return [el for el in self.elements if el["tag"] == tag]


def _report(out: Path) -> tuple[Report, argparse.Namespace]:
    report = Report(out, threads=1)
    report.sections.append(("Task success rate (tabletop, test episodes)", TABLE))
    report.sections.append(("One OVMM instruction in a household scene (`lovmm run`)", "\n".join([
        f"Instruction: *{quickstart.markdown_literal(INSTRUCTION)}*", "", "Parsed subtasks:", "",
        "1. go to the 'living room carpet', then 'put the red block in the bowl'",
        "2. go to the 'balcony bed', then 'put the red block in the bowl'", "",
        "**Task success rate: 0.50**"])))
    report.images.append(("affordance.png", "Affordances of the trained model: pick heatmap, place heatmaps"))
    report.images.append(("ovmm_strip.png", f'OVMM episode strip: "{INSTRUCTION}"'))
    report.commands += [
        "lovmm demos --task sofa-pack-boxes --split train --n 10 --out /tmp/qs/demos",
        ("lovmm eval --checkpoint /tmp/qs/train/checkpoints/last.ckpt --tasks carpet-bed-put-block-in-bowl,"
         "sofa-pack-boxes --episodes 10 --out /tmp/qs/eval/lovmm-tiny"),
        shlex.join(["lovmm", "run", INSTRUCTION + " ```", "--scene", "living-room-a", "--out", "/tmp/qs/ovmm"]),
    ]
    report.stage("demos", 1.5, tasks=["sofa-pack-boxes", "carpet-bed-put-block-in-bowl"], train_per_task=10)
    report.stage("eval", 30.0, mean_tsr={"lovmm-tiny": 0.488}, episodes_per_task=10)
    args = argparse.Namespace(tasks=["sofa-pack-boxes", "carpet-bed-put-block-in-bowl"], demos=10,
                              config=["configs/tiny.yaml"], steps=600, train_minutes=4.0, episodes=10)
    return report, args


def test_report_page_renders_the_markdown_and_escapes_user_text(tmp_path):
    report, args = _report(tmp_path)
    write_report(report, args)
    readme = (tmp_path / "README.md").read_text()
    page_html = (tmp_path / "index.html").read_text()
    # the page is the README's own text, rendered
    assert page_html == markdown_to_html(readme, "lovmm quickstart report")
    assert "| --- " in readme or "|:---|" in readme
    page = Page()
    page.feed(page_html)
    for tag in ("h1", "h2", "h3", "table", "th", "td", "strong", "em", "code", "pre", "ol", "li", "figure",
                "figcaption", "img", "style"):
        assert page.tags(tag), f"no <{tag}> in the page"
    text = "".join(page.text)
    for raw in ("|:---", "| ---", "---|", "###", "## ", "**", "```bash", "![", "](affordance.png)"):
        assert raw not in text, f"raw Markdown {raw!r} left in the page's text"

    # user text: shown literally, never interpreted
    assert not page.tags("script") and "<script" not in page_html.lower()
    assert "javascript:" not in "".join(a["attrs"].get("href", "") for a in page.tags("a"))
    em_texts = [el["text"] for el in page.tags("em")]
    assert INSTRUCTION in em_texts  # `*red*`, backticks and the link stay as written
    captions = [el["text"] for el in page.tags("figcaption")]
    assert captions == ["Affordances of the trained model: pick heatmap, place heatmaps",
                        f'OVMM episode strip: "{INSTRUCTION}"']
    imgs = page.tags("img")
    assert [i["attrs"]["src"] for i in imgs] == ["affordance.png", "ovmm_strip.png"]
    assert imgs[1]["attrs"]["alt"] == f'OVMM episode strip: "{INSTRUCTION}"'
    # each figure links to its file (full resolution); the instruction's javascript: link is no link
    assert [a["attrs"]["href"] for a in page.tags("a")] == ["affordance.png", "ovmm_strip.png"]

    # the best values bold, numbers right-aligned, labels not
    assert [el["text"] for el in page.tags("strong")][:2] == ["57.6", "48.8"]
    cells = {el["text"].strip(): el["attrs"].get("style", "") for el in page.tags("td")}
    assert cells["57.6"] == cells["40.0"] == cells["–"] == "text-align:right"
    assert cells["LOVMM (tiny) (n=10) [10 ep]"] == "text-align:left"
    assert cells["1.5"] == "text-align:right"  # the stages table's seconds
    assert "tasks: sofa-pack-boxes, carpet-bed-put-block-in-bowl; train per task: 10" in cells

    # the commands: one code block, each command whole (a ``` inside a command does not close it)
    (pre,) = page.tags("pre")
    code = [el for el in page.tags("code") if el["text"] == pre["text"]]
    assert code and code[0]["attrs"].get("class") == "language-bash"
    assert shlex.split(pre["text"].replace("\\\n", "")) == [w for c in report.commands for w in shlex.split(c)]
    assert "Commands" in [el["text"] for el in page.tags("h2")][-1]


def test_wrap_command_breaks_before_options_and_keeps_the_words():
    cmd = ("lovmm eval --checkpoint /tmp/qs/train/checkpoints/last.ckpt --tasks carpet-bed-put-block-in-bowl,"
           "sofa-pack-boxes --episodes 10 --out '/tmp/a folder/eval'")
    wrapped = wrap_command(cmd, width=60)
    lines = wrapped.splitlines()
    assert len(lines) > 1 and all(ln.endswith(" \\") for ln in lines[:-1])
    assert all(ln.startswith("    --") for ln in lines[1:])
    assert shlex.split(wrapped.replace("\\\n", "")) == shlex.split(cmd)
    assert wrap_command("lovmm demos --n 2") == "lovmm demos --n 2"


@pytest.mark.parametrize("lang", ["put the cyan blocks to the gray bowl",
                                  "put the $5 brown blocks on the living room carpet to the green bowl $ " * 3])
def test_affordance_title_clears_the_rotation_labels(tmp_path, monkeypatch, lang):
    """The instruction above the figure does not overprint any panel's title (the θ labels)."""
    from lovmm.core.observation import Observation

    seen = {}
    save = plots._save

    def checking_save(fig, path, dpi=110):
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        title = fig._suptitle.get_window_extent(renderer)
        panels = [ax.title.get_window_extent(renderer) for ax in fig.axes if ax.get_title()]
        seen["panel_titles"] = [ax.get_title() for ax in fig.axes]
        seen["lowest_title_gap"] = min(title.y0 - p.y1 for p in panels)
        seen["inside"] = title.x0 >= 0 and title.x1 <= fig.bbox.width
        return save(fig, path, dpi)

    monkeypatch.setattr(plots, "_save", checking_save)
    rng = np.random.default_rng(0)
    obs = Observation(rng.integers(0, 255, (64, 32, 3), dtype=np.uint8), np.zeros((64, 32), np.float32),
                      np.array([[0.0, 1.0], [-0.25, 0.25], [0.0, 0.3]]))
    action = {"pick_heatmap": rng.random((64, 32)), "place_heatmap": rng.random((36, 64, 32)),
              "pick_px": [20, 10], "place_px": [40, 20], "place_rot": 18,
              "pick_pose": np.array([0.3, 0.0, 0.02, 0, 0, 0, 1.0]),
              "place_pose": np.array([0.6, 0.1, 0.02, 0, 0, 0, 1.0]), "roll": 0.01, "pitch": -0.02, "z": 0.07}
    out = plots.plot_affordance(obs, obs, action, tmp_path / "affordance.png", lang=lang)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "θ=180° *" in seen["panel_titles"]
    assert seen["lowest_title_gap"] >= 0, "the instruction overprints a panel title"
    assert seen["inside"], "the instruction runs past the figure's edges"

"""The agent takes a free-text workspace phrase and finds it on the learned embedder's map."""

from __future__ import annotations

from lovmm.agent import OvmmAgent
from lovmm.lang.subtask import Subtask
from lovmm.sim.household_env import OvmmEnv


def test_a_synonym_phrase_is_localised_and_reached_with_the_default_embedder():
    agent = OvmmAgent()
    assert agent.embedder == "lseg-tiny"
    with OvmmEnv("bedroom-sofa-pack-boxes", "test", 0) as env:
        env.reset()
        sub = Subtask("the couch in the bedroom", "pack all the red blocks to the brown box")
        episode = agent.run(env, subtasks=[sub], max_steps=1)
    nav = episode.navigation[0]
    assert nav["truth"] == "bedroom sofa" and nav["localised"] is True, nav
    assert nav["observes"] == "bedroom sofa" and episode.localized["the couch in the bedroom"] is True
    assert episode.grid.meta["embedder_info"]["oracle"] is False
    assert episode.queries["the couch in the bedroom"].referent == "sofa"

"""scoe_env against the C++ side: every figure here is compared with what the
`scoe` binary prints for the same scenario and actions (replay, solve, render,
scenario sample/id/get/count), so the module cannot drift from the rules it
wraps. Run by ctest (label `python`) with PYTHONPATH=<build>/python and
SCOE_BIN_DIR=<build>."""

import json
import os
import subprocess

import numpy as np
import pytest

import scoe_env

SCOE = os.path.join(os.environ["SCOE_BIN_DIR"], "client", "scoe")
LETTERS = "NESWPD"


def scoe(*args):
    r = subprocess.run([SCOE, *args], capture_output=True, text=True, check=True)
    return r.stdout


@pytest.fixture(scope="module")
def space():
    return scoe_env.default_space()


def test_spaces_describe_the_observation_and_actions(space):
    env = scoe_env.FactoryEnv()
    assert env.observation_space.shape == (5, space.rows, space.cols) == (5, 7, 8)
    assert env.observation_space.dtype == np.float32
    assert env.action_space.n == 6
    assert env.action_space.shape == ()
    assert env.action_space.dtype == np.int64
    obs, _ = env.reset(options={"scenario": 12818})
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    assert not env.observation_space.contains(obs.astype(np.float64))
    assert env.action_space.contains(5) and not env.action_space.contains(6)


def test_observation_planes(space):
    env = scoe_env.FactoryEnv(space)
    obs, info = env.reset(options={"scenario": "5,5;4,4;2,2;0,0"})
    assert info["scenario"] == "0,0;2,2;4,4;5,5"
    agent, obstacles, stations, available, targets = obs
    x, y = env.agent
    assert agent.sum() == 1 and agent[x, y] == 1
    assert sorted(zip(*np.nonzero(obstacles))) == [(0, 0), (2, 2), (4, 4), (5, 5)]
    # The render draws each workstation as its type letter.
    grid = [line.split()[1:] for line in env.render().splitlines()[2:9]]
    letters = {(r, c) for r in range(7) for c in range(8) if grid[r][c].isalpha()}
    assert len(letters) == 5 and grid[x][y] == "@"
    assert set(zip(*np.nonzero(stations))) == letters
    assert available.sum() > 0 and targets.sum() == 0  # nothing carried yet
    # The first pick-up of the optimal plan: an item leaves its workstation
    # and the places it can go light up.
    plan = env.optimum().plan
    for a in plan[: plan.index(4) + 1]:
        obs, *_ = env.step(a)
    assert env.carried >= 0
    assert obs[3].sum() == available.sum() - 1 and obs[4].sum() >= 1
    assert np.all(obs[4][obs[4] > 0] == 1) and np.all(obs[2][obs[4] > 0] == 1)


def replay(text, actions):
    lines = scoe("replay", "--scenario", text,
                 "--actions", ",".join(LETTERS[a] for a in actions)).splitlines()
    return [json.loads(l) for l in lines[:-1]], json.loads(lines[-1])


def action_lists(space, scenario, seed):
    """The optimal plan, the plan with a few random actions inserted, and 150
    random actions (an episode that runs out of steps)."""
    rng = np.random.default_rng(seed)
    plan = space.optimum(scenario).plan
    noisy = list(plan)
    for _ in range(6):
        noisy.insert(int(rng.integers(len(noisy))), int(rng.integers(6)))
    return [plan, noisy, [int(a) for a in rng.integers(0, 6, space.max_steps)]]


@pytest.mark.parametrize("scenario_id", [0, 12818, 100000, 229764])
def test_rewards_and_ends_match_scoe_replay(space, scenario_id):
    env = scoe_env.FactoryEnv(space)
    text = space.scenario(scenario_id)
    for kind, actions in zip(("optimal", "noisy", "random"),
                             action_lists(space, scenario_id, scenario_id)):
        steps, final = replay(text, actions)
        _, info = env.reset(options={"scenario": scenario_id})
        assert info == {"scenario_id": scenario_id, "scenario": text}
        total = 0
        for a, want in zip(actions, steps):
            obs, reward, terminated, truncated, info = env.step(a)
            total += reward
            assert reward == want["reward"]
            assert list(env.agent) == want["agent"]
            assert env.carried == want["carrying"]
            assert env.t == want["t"]
            assert (terminated or truncated) == want["done"]
            if want["done"]:
                break
            assert info == {}
        assert len(steps) == env.t and total == final["score"]
        if kind == "optimal":
            assert terminated and total == space.optimum(scenario_id).score
        if kind == "random":
            assert env.t == space.max_steps and truncated
        if final["success"] or final["steps"] == space.max_steps:
            assert info == {"success": final["success"], "score": final["score"],
                            "steps": final["steps"]}
            assert terminated == final["success"]
            assert truncated == (not final["success"])


def test_optimal_plan_reaches_the_optimum(space):
    env = scoe_env.FactoryEnv(space)
    for sid in space.sample(seed=5, count=4):
        env.reset(options={"scenario": sid})
        opt = env.optimum()
        want = json.loads(scoe("solve", "--scenario", space.scenario(sid)))
        assert (opt.score, opt.moves, opt.plan_text) == (
            want["score"], want["moves"], want["plan"])
        total = 0
        for a in opt.plan:
            _, r, terminated, truncated, info = env.step(a)
            total += r
        assert terminated and not truncated
        assert total == opt.score == info["score"]


def test_scenario_space_matches_the_cli(space):
    assert space.count == len(space) == int(scoe("scenario", "count")) == 229765
    want = scoe("scenario", "sample", "--seed", "7", "--count", "5").split()
    ids = space.sample(seed=7, count=5)
    assert [space.scenario(i) for i in ids] == want
    assert ids == [int(scoe("scenario", "id", "--scenario", t)) for t in want]
    assert space.scenario(12818) == scoe("scenario", "get", "--id", "12818").strip()
    assert space.id("5,5;0,0;4,4;2,2") == 12818
    assert space.canonical("5,5;0,0;4,4;2,2") == "0,0;2,2;4,4;5,5"
    assert space.check("0,0;2,2;4,4;5,5") == ""
    assert space.render(12818) == scoe("render", "--scenario", space.scenario(12818))


def test_reset_samples_the_cli_stream_and_seed_replays_it(space):
    env = scoe_env.FactoryEnv(space)
    want = scoe("scenario", "sample", "--seed", "3", "--count", "4").split()
    got = [env.reset(seed=3)[1]["scenario"]] + [
        env.reset()[1]["scenario"] for _ in range(3)]
    assert got == want
    assert env.reset(seed=3)[1]["scenario"] == want[0]


def test_episode_rules():
    env = scoe_env.FactoryEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(0)
    env.reset(options={"scenario": 0})
    n = 0
    while True:
        n += 1
        *_, terminated, truncated, info = env.step(4)  # invalid pick-ups
        if terminated or truncated:
            break
    assert (n, terminated, truncated) == (150, False, True)
    assert info == {"success": False, "score": -50 * 150, "steps": 150}
    with pytest.raises(RuntimeError, match="episode ended at step 150"):
        env.step(0)
    obs, _ = env.reset()
    assert env.t == 0 and not env.done
    env.step(np.int64(1))  # NumPy integers are actions too


def test_bad_input_names_what_is_wrong():
    env = scoe_env.FactoryEnv()
    env.reset(options={"scenario": 12818})
    for bad in (6, -1):
        with pytest.raises(ValueError, match=f"action {bad} is out of range"):
            env.step(bad)
    with pytest.raises(TypeError):
        env.step("N")
    with pytest.raises(TypeError):
        env.step(1.0)
    with pytest.raises(ValueError, match=r"229765.*0\.\.229764|0\.\.229764.*229765"):
        env.reset(options={"scenario": 229765})
    with pytest.raises(ValueError, match="-3"):
        env.reset(options={"scenario": -3})
    with pytest.raises(ValueError, match="unknown key 'scenario_id'"):
        env.reset(options={"scenario_id": 1})
    with pytest.raises(TypeError, match="options: expected a dict"):
        env.reset(options=[("scenario", 1)])
    with pytest.raises(TypeError, match="scenario: expected an id"):
        env.reset(options={"scenario": 1.5})
    with pytest.raises(ValueError, match="9,9"):
        env.reset(options={"scenario": "9,9;1,2;3,4;5,6"})
    with pytest.raises(ValueError, match='"0,0;0,0;1,1;2,2" is not valid: two obstacles'):
        env.reset(options={"scenario": "0,0;0,0;1,1;2,2"})
    walled_in = "0,1;1,0;1,2;2,1"  # the four cells around the start
    with pytest.raises(ValueError, match=f'"{walled_in}" is not valid'):
        env.reset(options={"scenario": walled_in})
    with pytest.raises(ValueError, match="does not fit 64 bits"):
        env.reset(options={"scenario": 2**70})
    with pytest.raises(TypeError):
        env.reset(5)  # seed is keyword-only, as in Gymnasium
    # The failed resets left the episode as it was.
    assert env.scenario_id == 12818 and env.t == 0
    space = scoe_env.default_space()
    assert space.check(walled_in) != "" and space.check("0,1;0,2;0,3;1,0") == ""
    with pytest.raises(ValueError, match="3 cells given"):
        space.id("0,1;0,2;0,3")
    with pytest.raises(ValueError, match="out of range"):
        space.scenario(-1)
    with pytest.raises(RuntimeError, match="cannot open .no_such_layout"):
        scoe_env.ScenarioSpace("no_such_layout.textproto")

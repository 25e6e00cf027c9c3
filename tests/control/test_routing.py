"""Routing around blocks: the geometry, the router's memory, the controller's aim, and what it
changes for the shipped location policy on a scene with a block halfway to the target."""

import math

import pytest
import torch

from padl.control.controller import Controller, aimed_at, task_goal
from padl.control.parser import CommandParser
from padl.control.routing import (
    BODY_HALF_WIDTH,
    CLEARANCE,
    REACH,
    Obstacle,
    Router,
    approach_point,
    blocking,
    side_of,
    waypoint,
)
from padl.control.scene_file import parse_scene
from padl.embedding.space import SkillSpace
from padl.rl.policy import load_policy
from padl.sim import SceneConfig, SimConfig, make_simulator

HALFWAY = parse_scene({"blocks": [{"name": "red", "pos": [4.0, 0.0]}, {"name": "blue", "pos": [2.0, 0.0]}]})
HALFWAY_FAR = parse_scene({"blocks": [{"name": "red", "pos": [8.0, 0.0]}, {"name": "blue", "pos": [4.0, 0.0]}]})


def test_a_block_near_the_path_blocks_it_and_one_aside_behind_or_beyond_does_not():
    ob = lambda x, y: Obstacle("b", (x, y), 0.28)  # noqa: E731
    assert blocking((0, 0), (4, 0), [ob(2.0, 0.5)]) is not None
    reach = 0.28 + CLEARANCE + BODY_HALF_WIDTH
    assert blocking((0, 0), (4, 0), [ob(2.0, reach + 0.01)]) is None
    assert blocking((0, 0), (4, 0), [ob(-1.0, 0.0)]) is None  # behind
    assert blocking((0, 0), (4, 0), [ob(5.0, 0.0)]) is None  # beyond the target
    first = blocking((0, 0), (4, 0), [Obstacle("far", (3, 0), 0.2), Obstacle("near", (1.5, 0.1), 0.2)])
    assert first.name == "near"
    assert side_of((0, 0), (4, 0), (1, 1)) == 1 and side_of((0, 0), (4, 0), (1, -1)) == -1


def test_the_waypoint_stands_beside_the_block_across_the_path():
    ob = Obstacle("b", (2.0, 0.0), 0.28)
    left = waypoint((0, 0), (4, 0), ob, +1)
    assert left == pytest.approx((2.0, 0.28 + CLEARANCE + BODY_HALF_WIDTH))
    diagonal = waypoint((0, 0), (4, 4), Obstacle("b", (2.0, 2.0), 0.28), -1)
    offset = (diagonal[0] - 2.0, diagonal[1] - 2.0)
    assert offset[0] > 0 > offset[1] and math.hypot(*offset) == pytest.approx(0.28 + CLEARANCE + BODY_HALF_WIDTH)


def test_the_router_keeps_its_waypoint_until_reached_then_counts_the_block_passed():
    router, blue = Router(), [Obstacle("blue", (2.0, 0.05), 0.28), Obstacle("red", (4.0, 0.0), 0.28)]
    first = router.aim(0, (0.0, 0.0), "red", (4.0, 0.0), blue)
    assert first is not None and first[1] < 0  # the block leans left of the path: pass it on the right
    assert router.detour(0, "red") == "blue"
    assert router.aim(0, (0.5, -0.3), "red", (4.0, 0.0), blue) == first  # kept, not recomputed
    near = (first[0] - 0.5 * REACH, first[1])
    assert router.aim(0, near, "red", (4.0, 0.0), blue) is None  # reached: straight on
    assert router.aim(0, (1.0, 0.0), "red", (4.0, 0.0), blue) is None  # and blue stays passed
    assert router.aim(1, (0.0, 0.0), "red", (4.0, 0.0), blue) == first  # another character routes anew


def test_after_a_detour_an_approach_point_short_of_the_target_comes_before_the_target():
    assert approach_point((0.0, 0.0), (7.0, 0.0), 2.0) == pytest.approx((5.0, 0.0))
    assert approach_point((0.0, 0.0), (3.0, 4.0), 2.0) == pytest.approx((1.8, 2.4))
    assert approach_point((0.0, 0.0), (2.5, 0.0), 2.0) is None  # too near for one
    assert approach_point((0.0, 0.0), (7.0, 0.0), 0.0) is None
    router, blocks = Router(), [Obstacle("green", (3.5, -0.3), 0.28), Obstacle("blue", (7.0, 0.0), 0.28)]
    detour = router.aim(0, (0.0, 0.0), "blue", (7.0, 0.0), blocks, approach_m=2.0)
    assert detour is not None and detour[1] > 0  # round green on the left
    assert router.aim(0, detour, "blue", (7.0, 0.0), blocks, approach_m=2.0) == pytest.approx((5.0, 0.0))
    assert router.approach(0, "blue") == pytest.approx((5.0, 0.0)) and router.detour(0, "blue") is None
    assert router.aim(0, (4.0, 0.6), "blue", (7.0, 0.0), blocks, approach_m=2.0) == pytest.approx((5.0, 0.0))
    assert router.aim(0, (5.2, 0.1), "blue", (7.0, 0.0), blocks, approach_m=2.0) is None  # reached: the target
    assert router.approach(0, "blue") is None
    # without an approach distance the target follows the detour at once; with no detour there is none
    plain = Router()
    assert plain.aim(0, detour, "blue", (7.0, 0.0), blocks) is not None  # the detour is chosen here
    assert plain.aim(0, detour, "blue", (7.0, 0.0), blocks) is None
    clear = Router()
    assert clear.aim(0, (0.0, 3.0), "blue", (7.0, 3.0), blocks, approach_m=2.0) is None
    # none where it would stand on another block: 2 m short of red is where blue stands
    halfway, short = Router(), [Obstacle("blue", (2.0, 0.05), 0.28), Obstacle("red", (4.0, 0.0), 0.28)]
    point = halfway.aim(0, (0.0, 0.0), "red", (4.0, 0.0), short, approach_m=2.0)
    assert halfway.aim(0, point, "red", (4.0, 0.0), short, approach_m=2.0) is None


def test_the_controller_aims_the_policy_at_the_waypoint_only_with_routing(policies_dir):
    policies = {"location": load_policy(policies_dir / "location")}
    space = SkillSpace.load()
    for routing in (True, False):
        with make_simulator(SimConfig(num_envs=1, threads=1), SceneConfig(blocks=HALFWAY.blocks)) as sim:
            ctl = Controller(sim, policies, CommandParser(HALFWAY.names), space, routing=routing)
            ctl.set_commands("go to the red block", "walk forward")
            state = sim.get_state()
            step = ctl.step()
            from padl.character.observation import observation_indices, observe_state

            aim = aimed_at(state, 0, step.waypoints) if routing else state
            obs = torch.cat((observe_state(state, observation_indices(sim.layout)), task_goal("location", aim, 0),
                             space.encode_text(["walk forward"])[0][None]), dim=-1)
            assert torch.allclose(step.actions, policies["location"].act(obs), atol=1e-5)
            assert (step.detour == "blue") == routing and (0 in step.waypoints) == routing
            if routing:  # the goal is the waypoint's position, not the red block's
                goal = task_goal("location", aim, 0)[0]
                assert goal[1].abs() > 0.5 and goal[0] == pytest.approx(2.0, abs=0.05)


def test_a_new_task_command_routes_again_around_a_block_passed_before(policies_dir):
    policies = {"location": load_policy(policies_dir / "location")}
    with make_simulator(SimConfig(num_envs=1, threads=1), SceneConfig(blocks=HALFWAY.blocks)) as sim:
        ctl = Controller(sim, policies, CommandParser(HALFWAY.names), SkillSpace.load())
        ctl.set_commands("go to the red block", "walk forward")
        point = ctl.step().waypoints[0]
        blocks = [Obstacle("red", (4.0, 0.0), 0.28), Obstacle("blue", (2.0, 0.0), 0.28)]
        assert ctl.router.aim(0, point, "red", (4.0, 0.0), blocks) is None  # reached: blue counts as passed
        ctl.set_commands("go to the red block")  # given again, from the start
        assert ctl.step().detour == "blue"


def test_routing_passes_a_block_in_the_way_that_the_straight_path_walks_into():
    """The shipped location policy, 16 perturbed starts each way (docs/control.md, Routing)."""
    from padl.control.play import default_policies_dir
    from padl.eval.routing import evaluate_routing

    routed = evaluate_routing(HALFWAY, "red", default_policies_dir(), routing=True, seconds=8.0, seed=0)
    straight = evaluate_routing(HALFWAY, "red", default_policies_dir(), routing=False, seconds=8.0, seed=0)
    assert straight["touched"] >= 12  # walking straight, nearly every character hits the blue block
    assert routed["touched"] <= straight["touched"] - 4
    # the detour's way back is a turn to the left, which the policy makes through the mirror
    assert routed["success"] >= max(6, straight["success"] + 4)


def test_routing_arrives_at_a_far_target_past_a_block_halfway_in_12_of_16_episodes():
    """8 m to the target, the block at 4 m (padl/data/scenes/halfway_far.yaml): room for the shipped
    location policy to turn back after the detour, which it lacks at 4 m (docs/control.md, Routing)."""
    from padl.control.play import default_policies_dir
    from padl.eval.routing import evaluate_routing

    routed = evaluate_routing(HALFWAY_FAR, "red", default_policies_dir(), routing=True, seconds=10.0, seed=0)
    straight = evaluate_routing(HALFWAY_FAR, "red", default_policies_dir(), routing=False, seconds=10.0, seed=0)
    assert routed["success"] >= 12 and routed["touched"] <= 1
    assert straight["success"] <= routed["success"] - 3


def test_the_strike_meets_its_block_head_on_after_a_detour_and_tips_it():
    """`make demo`'s scene: blue 7 m ahead, green just right of the way. The shipped strike policy,
    routed round green, passes blue at a glancing angle without tipping it unless an approach
    point 2 m short of blue comes first (docs/control.md, Routing)."""
    from pathlib import Path

    from padl.control.play import default_policies_dir
    from padl.control.scene_file import load_scene
    from padl.eval.routing import evaluate_routing

    scene = load_scene(Path("padl/data/scenes/demo.yaml"))
    runs = {approach: evaluate_routing(scene, "blue", default_policies_dir(), routing=True, seconds=14.0, seed=0,
                                       task="strike", approach=approach) for approach in (True, False)}
    assert runs[True]["task"] == "strike" and runs[True]["approach"] and not runs[False]["approach"]
    assert runs[True]["success"] >= 12
    assert runs[False]["success"] <= runs[True]["success"] - 8

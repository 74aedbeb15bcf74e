"""Grasps planned in part on inferred surface must hold as grasps on complete scans do. On
segmented frames from the virtual sensor (up given), over several seeds and objects of
different kinds, every grasp the planner answers passes check (h) (the squeeze balance, and
a weight along each axis) under every kept completion hypothesis, with the contacts taken to
that hypothesis's surface and the centre of mass and mass it implies; and a grasp with a
contact on inferred surface is under the margin (Q above ``inferred_min_quality``) only when
the planner searched on for one within it for ``margin_rounds`` rounds, or until its rounds
or its time ran out."""
from dataclasses import replace

import numpy as np
import pytest

from fingertip_grasp_ros.core.grasp.disturbance import GRAVITY, barrett_disturbance_resistance
from fingertip_grasp_ros.core.grasp.equilibrium import BH8_282_STALL_TORQUES, barrett_equilibrium
from fingertip_grasp_ros.core.grasp.shape_hypotheses import ShapeHypothesis
from fingertip_grasp_ros.core.planner import GraspPlanner
from fingertip_grasp_ros.core.planner_config import PlannerConfig
from fingertip_grasp_ros.sim.objects import load_object
from fingertip_grasp_ros.sim.tabletop import TabletopScene

SEEDS = (0, 1, 2)


class _Hold:
    """Check (h) of one answered grasp on every kept hypothesis."""

    def __init__(self, prepared, grasp, config):
        self.limits = {name: config.disturbance_torque_factor * torque
                       for name, torque in BH8_282_STALL_TORQUES.items()}
        hypotheses = [ShapeHypothesis.of(h.cloud.points, h.cloud.normals, h.kind,
                                         config.object_mass)
                      for h in prepared.completion.hypotheses]
        # the planner's own centre and mass for the hypothesis it planned on
        hypotheses[0] = replace(hypotheses[0], centre=prepared.hierarchy.space.centroid,
                                mass=grasp.mass)
        self.cases = [(grasp.contacts, grasp.contact_normals, hypotheses[0])]
        self.cases += [(*h.moved(grasp.contacts)[:2], h) for h in hypotheses[1:]]
        self.grasp, self.config = grasp, config

    def worst_unbalanced(self) -> float:
        g = self.grasp
        return max(barrett_equilibrium(c, n, g.joint_positions, g.position, g.quat_xyzw,
                                       h.centre, self.config.friction).unbalanced_share(
                                           h.mass * GRAVITY) for c, n, h in self.cases)

    def axis_loads_resisted(self) -> bool:
        g, config = self.grasp, self.config
        return all(barrett_disturbance_resistance(
            c, n, g.joint_positions, g.position, g.quat_xyzw, h.centre, config.friction,
            h.mass, friction_share=config.disturbance_friction, joint_limits=self.limits,
            acceleration=config.disturbance_load * GRAVITY,
            tolerance=config.disturbance_tolerance).all_resisted for c, n, h in self.cases)


# the bunny's views keep one mirror plane, random_63's (a bumpy shape) two on some seeds
@pytest.mark.parametrize('name, alternatives', [('bunny', False), ('random_63', True)])
def test_every_one_view_grasp_holds_under_every_kept_hypothesis(name, alternatives, manifold):
    scene = TabletopScene(load_object(name))
    # 40 rounds, as the evaluations plan: on some CPUs' float kernels random_63's views with
    # two hypotheses find their grasp after round 20 (rounds 26 and 33 under Sandybridge's)
    config = PlannerConfig(max_rounds=40, time_budget=300)
    planned = checked_on_another = 0
    with GraspPlanner(config, manifold=manifold) as planner:
        for seed in SEEDS:
            frame = scene.view(rng=np.random.default_rng(seed))
            cloud = replace(frame.segmented_cloud(), up=frame.up_optical)
            result = planner.plan(cloud, seed=seed)
            prepared, _ = planner.prepare(cloud)
            assert prepared.completion.method != 'none', prepared.completion.note
            for grasp in result.grasps:
                planned += 1
                checked_on_another += len(prepared.completion.hypotheses) - 1
                hold = _Hold(prepared, grasp, config)
                assert hold.worst_unbalanced() <= config.max_unbalanced, seed
                assert hold.axis_loads_resisted(), seed
                within = (np.all(grasp.contact_observed)
                          or grasp.quality > config.inferred_min_quality)
                # at least margin_rounds rounds after the first (which found one under it)
                searched_on = (result.rounds > config.margin_rounds
                               or result.rounds == config.max_rounds
                               or result.times['total'] >= config.time_budget)
                assert within or searched_on, (seed, grasp.quality, result.rounds)
    # the property must have been put to the test: some seed found a grasp
    assert planned > 0
    if alternatives:
        assert checked_on_another > 0

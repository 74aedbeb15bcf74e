"""The tunables of grasp realisation (:mod:`~fingertip_grasp_ros.core.grasp.realize`) and of
its checks (:mod:`~fingertip_grasp_ros.core.grasp.checks`)."""
from __future__ import annotations

from dataclasses import dataclass

from fingertip_grasp_ros.core.tunables import tunable, validate_tunables


@dataclass(frozen=True)
class RealizationConfig:
    """Tunables of realisation.

    Attributes
    ----------
    normal_weight : float
        Metres of pad-centre error that weigh like a unit of normal error, in alignment and
        descent. Range [0, 1] m.
    descent_iterations : int
        Function evaluations of the descent, per free variable. Range [1, 1000].
    preshape_opening : float
        Flexion (radians) every finger opens by before closing. Range [0, 2.44] rad.
    close_step : float
        Joint increment when closing, radians. Range (0, 0.5] rad.
    max_residual : float
        Largest reachability residual R(C*) accepted, code units. Range (0, 100].
    squeeze : float
        The descent aims the pad centres this far inside the surface, so that closing meets
        the surface before the joints reach the aimed configuration. Range [0, 0.05] m.
    squeeze_share : float
        ... but no deeper than this share of the object's thickness behind the contact: 5 mm
        into the spatula's 8 mm blade put the thumb's aim past the fingers', and the thumb
        closed on their side. Range [0, 1].
    thickness_width : float
        Radius (m) of the line inwards from a contact along which the thickness is measured
        (about the cloud's spacing). Range (0, 0.05] m.
    closing_reserve : float
        Flexion kept free below the joint limit in the descent, so the fingers can still close.
        Range [0, 1] rad.
    candidate_samples : int
        Nearest reachability samples tried, nearest first, until one aligns with the palm,
        knuckles and proximal links clear of the object. Range [1, 1000].
    min_quality : float
        Q the realised contacts must exceed to count as stable; a small margin above 0 so a
        grasp does not pass on rounding. Range [0, 1].
    inferred_min_quality : float
        The margin of a grasp with a contact on inferred (completed) surface, where the shape
        is a guess: its Q above this. A grasp under it is answered only when the rounds find
        none within it. On segmented single views (up given, r1) 11 of 16 grasps that
        dropped in the hold test had Q under 0.02, and 5 of 29 that held
        (docs/results.md). Range [0, 1].
    body_clearance : float
        In the final check, the palm, knuckles and proximal links must stay this far from the
        object. Range [0, 0.05] m.
    attempts : int
        Clear starts (of the ``candidate_samples``) taken through descent, closing and the
        checks before the hypothesis is given up; the first failure is the reason. A second
        start matters on thin parts, where the descent's compromise depends on its start.
        Range [1, 100].
    perturbation_radius : float
        The perturbation check: how far (m) each realised contact may move on the cloud and
        the grasp must stay force closure. Range [0, 0.05] m.
    perturbation_samples : int
        The perturbation check: perturbed grasps drawn (0 turns the check off). Range [0, 1000].
    corrections : int
        Contact corrections after a failed closing (step 5 of the module docstring): each
        costs a closing, and beyond a few they rarely turn a failure into a grasp.
        Range [0, 20].
    edge_margin : float
        The edges check: how near (m) a distal link may come to surface facing away from its contact,
        and (plus the cloud's spacing) the contact to cloud points facing away (0 turns the
        check off). Range [0, 0.05] m.
    edge_angle_deg : float
        The edges check: the angle between that surface's normal and the contact's beyond which it is
        an edge; a box's is 90, and much below 75 a curved object's sharper curves count too.
        Range [0, 180] deg.
    spread_window : float
        How far (radians) the descent may move the spread from its start's. Unbounded, the
        descent takes blade grasps (fingers 1 and 2 round a long edge, the thumb between them
        on the other face) to a spread near pi, all three pads on one face. Range [0, 3.15]
        rad.
    back_off : float
        When the descended, pre-shaped hand's palm or knuckles touch the object, how far (m)
        the palm may withdraw along its approach axis to clear it, keeping the descent's
        joints, before the attempt falls back to its undescended start. 0 turns it off.
        Range [0, 0.1] m.
    back_off_step : float
        Step (m) of that withdrawal. Range (0, 0.1] m.
    max_unbalanced : float
        The balance check: the most the closing torques may leave unbalanced, in object weights. The
        balance at first touch predicts the physics poorly (the fingertips keep closing past
        it and the object settles: spatula grasps 5-46 weights out of balance there hold), so
        only an absurd imbalance refuses a grasp; it ranks the rest. Range [0, 1000].
    disturbance_friction : float
        The loads check: the share of mu the cones against the loads get. BODex takes a half, for
        margin; against our physics test a half refused a third of the bunny's grasps that
        hold (docs/hold.md), so the check takes the hand's mu. Range (0, 1].
    disturbance_torque_factor : float
        The loads check: how many times its stall torque a joint holds against a load (the worm
        drives hold more than the motors press with). Range (0, 100].
    disturbance_load : float
        The loads check: the loads, in object weights. Range (0, 100].
    disturbance_tolerance : float
        The loads check: the share of a load that may stay unresisted. Range [0, 1].
    object_mass : float
        The balance and loads checks: the object's mass (kg); 0 takes its convex hull's volume at 400 kg/m^3.
        Range [0, 100] kg.
    """

    normal_weight: float = tunable(0.02, 0, 1, unit='m',
                                   doc='metres of pad error that weigh like one unit of normal '
                                       'error')
    descent_iterations: int = tunable(20, 1, 1000,
                                      doc='realisation descent evaluations per variable')
    preshape_opening: float = tunable(0.25, 0, 2.44, unit='rad',
                                      doc='flexion each finger opens by before closing')
    close_step: float = tunable(0.05, 0, 0.5, low_open=True, unit='rad',
                                doc='joint increment when closing')
    max_residual: float = tunable(1.0, 0, 100, low_open=True,
                                  doc='largest reachability residual accepted')
    squeeze: float = tunable(0.005, 0, 0.05, unit='m',
                             doc='how far inside the surface the descent aims the pads')
    squeeze_share: float = tunable(0.25, 0, 1,
                                   doc='the squeeze at most this share of the thickness behind '
                                       'the contact')
    thickness_width: float = tunable(0.002, 0, 0.05, low_open=True, unit='m',
                                     doc='radius of the line along which that thickness is '
                                         'measured')
    closing_reserve: float = tunable(0.3, 0, 1, unit='rad',
                                     doc='flexion kept free below the joint limit in the descent')
    candidate_samples: int = tunable(16, 1, 1000,
                                     doc='reachability samples tried when aligning the hand')
    min_quality: float = tunable(1e-3, 0, 1, doc='Q the realised contacts must exceed')
    inferred_min_quality: float = tunable(0.02, 0, 1,
                                          doc='Q a grasp with a contact on inferred surface'
                                              ' is preferred to exceed')
    body_clearance: float = tunable(1e-3, 0, 0.05, unit='m',
                                    doc='distance palm, knuckles and proximal links must keep '
                                        'from the object')
    attempts: int = tunable(2, 1, 100,
                            doc='hand starts taken through descent, closing and checks per '
                                'hypothesis')
    perturbation_radius: float = tunable(0.003, 0, 0.05, unit='m',
                                         doc='how far realised contacts may move and the grasp '
                                             'stay force closure')
    perturbation_samples: int = tunable(16, 0, 1000,
                                        doc='perturbed contact sets checked (0: no check)')
    corrections: int = tunable(4, 0, 20,
                               doc='closings re-aimed by the realised contact error after a '
                                   'failed one')
    edge_margin: float = tunable(0.002, 0, 0.05, unit='m',
                                 doc='edges check: nearest a distal link or a contact may come to '
                                     'an edge (0: off)')
    edge_angle_deg: float = tunable(75.0, 0, 180, unit='deg',
                                    doc="edges check: normal angle from the contact's that makes "
                                        'an edge')
    spread_window: float = tunable(0.5, 0, 3.15, unit='rad',
                                   doc='how far the descent may move the spread from its start '
                                       "sample's")
    back_off: float = tunable(0.02, 0, 0.1, unit='m',
                              doc='how far the palm may withdraw along its approach to clear the'
                                  ' object')
    back_off_step: float = tunable(0.002, 0, 0.1, low_open=True, unit='m',
                                   doc="step of the palm's withdrawal when it touches the object"
                                       ' (back_off)')
    max_unbalanced: float = tunable(100.0, 0, 1000,
                                    doc='most object weights the closing torques may leave '
                                        'unbalanced')
    disturbance_friction: float = tunable(1.0, 0, 1, low_open=True,
                                          doc='share of mu the friction cones get against the '
                                              'weight-sized loads')
    disturbance_torque_factor: float = tunable(2.0, 0, 100, low_open=True,
                                               doc='times its stall torque a joint holds against'
                                                   ' a load')
    disturbance_load: float = tunable(1.0, 0, 100, low_open=True,
                                      doc='the loads of the resistance check, in object weights')
    disturbance_tolerance: float = tunable(0.01, 0, 1,
                                           doc='share of a load that may stay unresisted')
    object_mass: float = tunable(0.0, 0, 100, unit='kg',
                                 doc="the object's mass for the load checks (0: its hull at 400 "
                                     'kg/m^3)')

    def __post_init__(self):
        validate_tunables(self)

"""How the simulated Barrett fingers close and press: the drive model both physics engines
(pybullet's :class:`~fingertip_grasp_ros.sim.grasp_scene.GraspScene` and MuJoCo's scene) run.

``'independent'`` drives every flexion joint by its own position-controlled motor towards its
closed limit, capped at the joint's effort (what the hold test did first). ``'torque_switch'``
drives each finger as the BH8-282's one motor and TorqueSwitch do: proximal and distal close
together (distal = proximal / 3) until the proximal joint's torque passes the breakaway torque;
then the proximal joint stays where it is (its worm drive is not backdrivable) and only the
distal joint closes, pressing with at most its stall torque. With ``lock_when_stalled`` a
stalled distal joint is held where it stopped too (the worm holds it with the motor off); a
held joint resists up to ``locked_effort``. With ``non_backdrivable`` the worm drives are
modelled as ratchets: a flexion joint's lower limit follows it as it closes, so no load can
open it again, while the distal motor keeps pressing with its stall torque; the proximal joint,
once it has let go, is held both ways.
"""
from __future__ import annotations

from dataclasses import dataclass

DRIVE_MODELS = ('independent', 'torque_switch')
#: Seconds the proximal joint's torque must stay above the breakaway torque for the
#: TorqueSwitch to let go.
BREAKAWAY_SECONDS = 0.01


@dataclass(frozen=True)
class FingerDrive:
    """How the simulated fingers close and press (see the module docstring).

    Attributes
    ----------
    model : str
        ``'independent'`` or ``'torque_switch'``.
    proximal_effort, distal_effort : float, optional
        Stall torques (N m) of the flexion joints; None takes the URDF's efforts.
    spread_effort : float, optional
        What holds the spread at its planned angle (N m); None: 10 times the URDF's.
    breakaway_torque : float
        ``'torque_switch'``: proximal joint torque (N m) at which the TorqueSwitch lets go of
        the proximal link (GraspIt!'s Barrett model: 0.5 N m).
    locked_effort : float, optional
        ``'torque_switch'``: the torque (N m) a joint that the worm drive holds resists;
        None takes the URDF's effort.
    lock_when_stalled : bool
        ``'torque_switch'``: hold a stalled distal joint where it stopped.
    non_backdrivable : bool
        ``'torque_switch'``: no load opens a flexion joint (worm drives), see the module
        docstring.
    closing_speed : float
        rad/s of the proximal joints while they close (the distal at a third of it).
    """

    model: str = 'independent'
    proximal_effort: float | None = None
    distal_effort: float | None = None
    spread_effort: float | None = None
    breakaway_torque: float = 0.5
    locked_effort: float | None = None
    lock_when_stalled: bool = False
    non_backdrivable: bool = False
    closing_speed: float = 1.0

    def __post_init__(self):
        if self.model not in DRIVE_MODELS:
            raise ValueError(f'model must be one of {DRIVE_MODELS}, got {self.model!r}')
        for name in ('proximal_effort', 'distal_effort', 'spread_effort', 'locked_effort'):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f'{name} must be > 0, got {value}')
        if not self.breakaway_torque > 0:
            raise ValueError(f'breakaway_torque must be > 0, got {self.breakaway_torque}')

    def stall_torque(self, joint: str, urdf_effort: float) -> float:
        """The stall torque (N m) this drive gives ``joint``, whose URDF effort is
        ``urdf_effort``: the spread is held at 10 times its URDF effort unless told."""
        if 'spread' in joint:
            return self.spread_effort or 10 * urdf_effort
        if 'proximal' in joint:
            return self.proximal_effort or urdf_effort
        return self.distal_effort or urdf_effort


#: The BH8-282 closing in a fingertip grasp (docs/hold.md): the TorqueSwitch lets go of the
#: proximal link, the distal presses with its 1 N m stall torque (Barrett: 20 N at 5 cm), the
#: proximal with 2 N m until it lets go, and the worm drives do not backdrive.
BH8_282_DRIVE = FingerDrive(model='torque_switch', proximal_effort=2.0, distal_effort=1.0,
                            non_backdrivable=True)

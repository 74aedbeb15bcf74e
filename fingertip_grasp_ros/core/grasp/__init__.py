"""Grasp physics and realisation: the L1 force-closure quality, contact normals, equilibrium
under the hand's torques, disturbance resistance, the checks a grasp must pass, and turning
contacts into a hand pose and joints."""

"""The reason codes of PlanGrasp (the service ``plan_grasp_typed`` and the action
``plan_grasp`` alike) by name, for clients that print or log an answer.

The names are read from the message type's own constants, so they are the ``.srv`` file's.
"""
from __future__ import annotations

from fingertip_grasp_interfaces.srv import PlanGrasp

#: Reason code -> name (0 -> 'OK', 2 -> 'CLOUD_REFUSED', ...), from PlanGrasp.Response.
REASON_NAMES = {getattr(PlanGrasp.Response, name): name for name in dir(PlanGrasp.Response)
                if name.isupper() and isinstance(getattr(PlanGrasp.Response, name), int)}


def reason_name(code: int) -> str:
    """The name of a PlanGrasp reason code (``reason_name(answer.reason)``); ``REASON_<code>``
    for a code this version does not know (a newer node's)."""
    return REASON_NAMES.get(int(code), f'REASON_{int(code)}')

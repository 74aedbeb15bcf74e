"""Clients print an answer's reason by name (``reason_name``), with the names of the .srv."""
from pathlib import Path

from fingertip_grasp_interfaces.action import PlanGrasp as PlanGraspAction
from fingertip_grasp_interfaces.srv import PlanGrasp

from fingertip_grasp_ros.ros.reasons import REASON_NAMES, reason_name

SRV = Path(__file__).resolve().parents[2] / 'interfaces' / 'fingertip_grasp_interfaces' / \
    'srv' / 'PlanGrasp.srv'


def test_every_reason_of_the_srv_file_has_its_name():
    declared = {}
    for line in SRV.read_text().splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[0] == 'uint8' and parts[2] == '=':
            declared[int(parts[3])] = parts[1]
    assert len(declared) >= 11
    assert REASON_NAMES == declared
    for code, name in declared.items():
        assert reason_name(code) == name
        assert getattr(PlanGraspAction.Result, name) == code  # the action's codes are the same


def test_an_answer_reason_prints_as_its_name_and_an_unknown_code_stays_readable():
    answer = PlanGrasp.Response(reason=PlanGrasp.Response.CLOUD_REFUSED)
    assert reason_name(answer.reason) == 'CLOUD_REFUSED'
    assert reason_name(200) == 'REASON_200'

"""What a plan's answer says: the summary line, and a plan cut to what one request asked for
(at most its ``max_grasps`` grasps, in its frame). No ROS types here: the node turns a
:class:`~fingertip_grasp_ros.ros.plan_jobs.Reply` into messages.
"""
from __future__ import annotations

import time

from fingertip_grasp_ros.core.geometry.transform_buffer import (
    ConnectivityError, TransformError, UnknownFrameError)
from fingertip_grasp_ros.ros.grasp_frames import transformed_grasp
from fingertip_grasp_ros.core.perception.scene_report import SceneReport, scene_report, taken_reason
from fingertip_grasp_ros.ros.plan_jobs import (
    CANCELLED, NO_TRANSFORM, OK, SHUTTING_DOWN, Answer, Reply, Waiter, result_reason)
from fingertip_grasp_ros.ros.stamps import stamp_ns, stamp_text

#: Most grasps one plan looks for (PlannerConfig.grasp_count's bound).
MOST_GRASPS = 100


def grasps_wanted(waiter: Waiter, default_count: int) -> int:
    """How many grasps a request asks for: its ``max_grasps`` (0: ``default_count``, the
    grasp_count parameter), at most :data:`MOST_GRASPS`."""
    return min(waiter.max_grasps or default_count, MOST_GRASPS)


def in_frame(grasps, source: str, target: str, stamp, lookup, wait: float) -> list:
    """``grasps`` (in ``source``) moved into ``target`` at ``stamp`` (a header's stamp).

    ``lookup(target, source, stamp_ns, wait)`` returns a RigidTransform or raises
    TransformError.
    """
    if target == source:
        return list(grasps)
    transform = lookup(target, source, stamp_ns(stamp), wait)
    return [transformed_grasp(g, transform, target) for g in grasps]


def unconnected_frames(targets, frame: str, lookup, wait: float) -> dict:
    """The frames of ``targets`` TF does not know or cannot connect to ``frame`` (waiting up
    to ``wait`` s for them), each with why. Checked before a plan; whether TF reaches the
    cloud's stamp is known only when the grasps move."""
    problems = {}
    for target in targets:
        if target and target != frame:
            try:
                lookup(target, frame, 0, wait)
            except (UnknownFrameError, ConnectivityError) as error:
                problems[target] = str(error)
            except TransformError:
                pass  # connected, though not at the latest time: the stamp decides later
    return problems


def answered_scene(answer: Answer, frame: str, lookup, wait: float) -> SceneReport | None:
    """The scene of ``answer``'s plan in ``frame`` (in the cloud's when TF cannot bring it
    there), or None when the plan prepared no scene."""
    result = answer.result
    if result is None or result.scene is None or not answer.frame:
        return None
    transform = None
    if frame and frame != answer.frame:
        try:
            transform = lookup(frame, answer.frame, stamp_ns(answer.header.stamp), wait)
        except TransformError:
            frame = answer.frame
    return scene_report(result.scene, answer.taken_reason, frame or answer.frame, transform)


def cut_answer(answer: Answer, waiter: Waiter, settings: dict, default_count: int, lookup,
               wait: float) -> Reply:
    """``answer`` cut to what ``waiter`` asked: at most max_grasps grasps, in its frame (its
    ``target_frame``, else the ``target_frame`` setting, else the cloud's), with the scene."""
    frame = waiter.target_frame or settings['target_frame'] or answer.frame
    if answer.reason != OK:
        return Reply(False, answer.reason, answer.message, answer.header,
                     scene=answered_scene(answer, frame, lookup, wait))
    wanted = grasps_wanted(waiter, default_count)
    stamp = answer.header.stamp
    try:
        grasps = in_frame(answer.result.grasps[:wanted], answer.frame, frame, stamp, lookup,
                          wait)
    except TransformError as error:
        return Reply(False, NO_TRANSFORM, f"no transform from '{answer.frame}' to "
                                          f"'{frame}' at {stamp_text(stamp)}: {error}",
                     answer.header)
    found = len(answer.result.grasps)
    text = f'{len(grasps)} grasp{"s" * (len(grasps) != 1)} of {wanted} asked'
    if found < wanted:
        text += (f' (the plan of this cloud looked for {answer.sought} and found {found})'
                 if answer.sought < wanted else f' (found {found} within the plan\'s budget)')
    return Reply(True, OK, f'{text}; {answer.message}', answer.header, grasps, frame,
                 settings['pregrasp_distance'], answered_scene(answer, frame, lookup, wait))


def plan_summary(result, note: str, times: dict) -> str:
    """One line on a plan: the best grasp, rounds, units, why it stopped, and its times."""
    best = result.grasp
    parts = []
    if best is not None:
        parts.append(f'best Q {best.quality:.4f}, R {best.residual:.3f}, '
                     f'{best.observed_contacts} of 3 contacts observed')
    parts.append(f'{result.rounds} round{"s" * (result.rounds != 1)}, '
                 f'{result.unit_count} fingertip units')
    if result.stopped:
        parts.append(f'stopped: {result.stopped}')
    tracking = result.tracking
    if tracking is not None:
        parts.append(('re-validated: the grasp of an earlier frame' + (
            ', moved with the object' if tracking.moved else '')) if tracking.revalidated
            else f'a new grasp ({tracking.reason})')
    if note:
        parts.append(note)
    order = ['queued', 'convert', 'views', *(k for k in result.times if k != 'total'),
             'plan', 'node']
    shown = ', '.join(f'{k} {times[k]:.2f}' for k in order if k in times)
    parts.append(f'times (s): {shown}')
    return '; '.join(parts)


def plan_message(reason: int, result, note: str, times: dict, preempted: bool = False) -> str:
    """An answer's message: the summary, with why a plan without a grasp ended."""
    summary = plan_summary(result, note, times)
    if reason == OK:
        return summary
    if reason == SHUTTING_DOWN:
        return f'the node is shutting down ({summary})'
    if reason == CANCELLED:
        return f'{"preempted by a request" if preempted else "cancelled"} ({summary})'
    return f'{result.reason} ({summary})'


def plan_answer(job, result, frame: str, note: str, times: dict, config,
                shutting_down: bool) -> Answer:
    """What the plan of ``job`` came to: ``result`` (a PlanResult in ``frame``) with its reason,
    message, times (``times`` gets the planner's and the node's) and why its object was
    taken."""
    times.update(result.times)
    times['plan'] = result.times.get('total', 0.0)
    times['node'] = time.monotonic() - job.created
    reason = result_reason(result, shutting_down)
    message = plan_message(reason, result, note, times, job.preempted)
    why = '' if result.scene is None else taken_reason(
        result.scene, job.options.describe_target(), config.target)
    return Answer(reason, message, job.header, result, frame, config.grasp_count, times, why)

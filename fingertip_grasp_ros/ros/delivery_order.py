"""Two orders rclpy's executor does not promise, and the node needs.

* A request for the newest cloud must see every cloud delivered before it. Under load the
  executor may run the request's callback before the callbacks of clouds that are already
  waiting in the subscription, or while one is being converted. :class:`CloudIntake` lets
  the request hold the subscription's callback group, take what is waiting itself, and only
  then read the newest cloud. It takes at most the subscription's history depth (all that
  can have been waiting when the request came): under a stream faster than conversion a new
  cloud is always waiting, and taking until none is would never end.
* A goal cancelled by its cancel callback must be CANCELING before its execute callback sees
  the cancelled answer, or it can only end ABORTED. rclpy marks it so right after the cancel
  callback returns; :class:`SettlingActionServer` runs the node's ``after_cancel`` then.
"""
from __future__ import annotations

import threading

from rclpy.action import ActionServer
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.qos import HistoryPolicy


class CloudIntake(MutuallyExclusiveCallbackGroup):
    """The cloud subscription's callback group, which a request can hold
    (:meth:`take_waiting`) to hand every waiting cloud to ``callback`` itself."""

    def __init__(self):
        super().__init__()
        self._released = threading.Condition()

    def ending_execution(self, entity):
        super().ending_execution(entity)
        with self._released:
            self._released.notify_all()

    def take_waiting(self, subscription, callback) -> int:
        """Wait for a cloud callback that is running to end, then call ``callback(message)``
        for each message ``subscription`` holds, at most its history depth (a KEEP_ALL
        subscription: :data:`MOST_TAKEN`); returns how many there were."""
        with self._released:
            while not self.beginning_execution(subscription):
                self._released.wait()  # ending_execution notifies
        taken = 0
        most = waiting_bound(subscription)
        try:
            while taken < most:
                with subscription.handle:
                    got = subscription.handle.take_message(subscription.msg_type,
                                                           subscription.raw)
                if got is None:
                    return taken
                callback(got[0])
                taken += 1
            return taken
        finally:
            self.ending_execution(subscription)


#: The most messages :meth:`CloudIntake.take_waiting` takes from a KEEP_ALL subscription.
MOST_TAKEN = 100


def waiting_bound(subscription) -> int:
    """How many messages can have been waiting in ``subscription``: its KEEP_LAST depth."""
    qos = subscription.qos_profile
    if qos.history == HistoryPolicy.KEEP_LAST and qos.depth > 0:
        return int(qos.depth)
    return MOST_TAKEN


class SettlingActionServer(ActionServer):
    """An ActionServer that calls ``after_cancel()`` once each cancel request is processed:
    every goal whose cancel was accepted is CANCELING by then."""

    def __init__(self, *args, after_cancel, **kwargs):
        super().__init__(*args, **kwargs)
        self._after_cancel = after_cancel

    async def _execute_cancel_request(self, request_header_and_message):
        try:
            await super()._execute_cancel_request(request_header_and_message)
        finally:
            self._after_cancel()


#: Whether this rclpy processes cancel requests where SettlingActionServer hooks in.
SETTLES_CANCELS = hasattr(ActionServer, '_execute_cancel_request')

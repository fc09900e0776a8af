"""Intra-process delivery for nodes composed into one process (exo_control hot_path).

rclpy has no intra-process communication: every subscription of every composed node gets its own copy of each
message from DDS and deserializes it in Python, and a topic published and subscribed inside the process makes a
round trip through the middleware. In the hot path that is 14 subscription callbacks per sample (joint_states x3,
imu x2, foot forces x4, gait_state x3, the two interaction-torque topics), and each costs tens of microseconds of
rclpy work before the node's own code runs (docs/rates.md).

:class:`IntraProcessHub` does what rclcpp's intra-process manager does, in Python and kept small:

- a topic that a composed node publishes is delivered to the composed subscribers of that topic as the same Python
  object, without DDS (it is still published on DDS for everyone else: recorder, other processes);
- a topic that comes from outside gets ONE DDS subscription in the process, and each message is handed to every
  composed subscriber of it.

Delivery keeps the executor's order: the subscribers of one message are called in the order they subscribed (node
construction order), and a message published inside a callback is queued and delivered after the current message
has reached all its subscribers, as an executor would dispatch it after the running callback. So the controller,
constructed first, still ticks on joint_states before the estimator and renderer and uses their previous outputs.
Subscribers must treat a delivered message as read-only (the nodes of this package copy what they keep).

The names a node subscribes to are resolved with the node's own remapping rules (``resolve_topic_name``), so
``-r wecc_node:interaction_torque:=x`` still moves one node only.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Any, Callable

from rclpy.node import Node
from rclpy.qos import QoSProfile


@dataclass
class _Subscriber:
    node: Node
    callback: Callable[[Any], None]


@dataclass
class _Topic:
    name: str
    msg_type: type
    qos: QoSProfile
    subscribers: list[_Subscriber] = field(default_factory=list)
    local_publishers: int = 0
    dds_subscription: Any = None


class HubSubscription:
    """What ``create_subscription`` returns to a composed node: the topic it is subscribed to."""

    def __init__(self, topic_name: str, msg_type: type) -> None:
        self.topic_name = topic_name
        self.msg_type = msg_type


class HubPublisher:
    """A composed node's publisher: publishes on DDS and hands the message to the composed subscribers."""

    def __init__(self, hub: IntraProcessHub, publisher) -> None:
        self._hub = hub
        self._publisher = publisher
        self.topic_name = publisher.topic_name

    def publish(self, msg) -> None:
        self._publisher.publish(msg)
        self._hub.deliver(self.topic_name, msg)

    def __getattr__(self, name: str):   # get_subscription_count, qos_profile, handle, destroy ...
        return getattr(self._publisher, name)


class IntraProcessHub:
    """Routes the topics of the nodes composed into one process (see the module docstring)."""

    def __init__(self) -> None:
        self.topics: dict[str, _Topic] = {}
        self._queue: deque[tuple[_Topic, Any]] = deque()
        self._delivering = False
        self.delivered = 0          # messages handed to composed subscribers without DDS
        self.dds_messages = 0       # messages taken from DDS by the hub's shared subscriptions

    # --- registration (during node construction) -------------------------------------------------------------
    def _topic(self, name: str, msg_type: type, qos: QoSProfile) -> _Topic:
        t = self.topics.get(name)
        if t is None:
            t = self.topics[name] = _Topic(name, msg_type, qos)
        elif t.msg_type is not msg_type:
            raise ValueError(f"composed nodes use {name} with two types: {t.msg_type.__name__} and "
                             f"{msg_type.__name__}")
        elif qos.depth > t.qos.depth:
            t.qos = qos          # the deepest queue any subscriber asked for (lockstep: LOCKSTEP_QOS)
        return t

    def subscribe(self, node: Node, msg_type: type, topic: str, callback: Callable[[Any], None],
                  qos: QoSProfile | int) -> HubSubscription:
        if isinstance(qos, int):
            qos = QoSProfile(depth=qos)
        name = node.resolve_topic_name(topic)
        t = self._topic(name, msg_type, qos)
        t.subscribers.append(_Subscriber(node, callback))
        return HubSubscription(name, msg_type)

    def publisher(self, publisher) -> HubPublisher:
        t = self.topics.get(publisher.topic_name)
        if t is None:
            t = self.topics[publisher.topic_name] = _Topic(publisher.topic_name, publisher.msg_type,
                                                          publisher.qos_profile)
        t.local_publishers += 1
        return HubPublisher(self, publisher)

    def connect(self, host: Node) -> list[str]:
        """After every node is constructed: one DDS subscription (on ``host``) per topic that only arrives from
        outside the process. Returns those topic names."""
        external = []
        for t in self.topics.values():
            if t.subscribers and not t.local_publishers and t.dds_subscription is None:
                t.dds_subscription = host.create_subscription(t.msg_type, t.name,
                                                              lambda msg, t=t: self._on_dds(t, msg), t.qos)
                external.append(t.name)
        return external

    # --- delivery --------------------------------------------------------------------------------------------
    def _on_dds(self, t: _Topic, msg) -> None:
        self.dds_messages += 1
        self._enqueue(t, msg)

    def deliver(self, topic_name: str, msg) -> None:
        t = self.topics.get(topic_name)
        if t is not None and t.subscribers:
            self.delivered += 1
            self._enqueue(t, msg)

    def _enqueue(self, t: _Topic, msg) -> None:
        self._queue.append((t, msg))
        if self._delivering:
            return              # published inside a callback: delivered after the running message
        self._delivering = True
        try:
            while self._queue:
                topic, m = self._queue.popleft()
                for sub in topic.subscribers:
                    try:
                        sub.callback(m)
                    except Exception as exc:   # one node's failure must not starve the others of the message
                        sub.node.get_logger().error(f"callback on {topic.name} failed: {exc!r}")
        finally:
            self._delivering = False


def composed(cls: type[Node], hub: IntraProcessHub) -> type[Node]:
    """``cls`` with its subscriptions and publishers routed through ``hub`` (same class name, same behaviour)."""

    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        if kwargs.get("raw"):
            return Node.create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs)
        return hub.subscribe(self, msg_type, topic, callback, qos_profile)

    def create_publisher(self, msg_type, topic, qos_profile, **kwargs):
        return hub.publisher(Node.create_publisher(self, msg_type, topic, qos_profile, **kwargs))

    return type(cls.__name__, (cls,), {"create_subscription": create_subscription,
                                       "create_publisher": create_publisher,
                                       "__module__": cls.__module__, "__doc__": cls.__doc__})

"""QoS of recorded topics, as rosbag2 (Jazzy) chooses, stores and replays it.

Profiles are rosbags :class:`~rosbags.interfaces.Qos` tuples; their enum values are the rmw
values rclpy uses, so conversion is by value and this module needs no rclpy. The rules are
rosbag2_storage's ``Rosbag2QoS::adapt_request_to_offers`` / ``adapt_offer_to_recorded_offers``:
subscribe reliable only if every publisher is reliable and transient-local only if every one
is, and replay the recorded profile when all publishers offered the same one.
"""

from dataclasses import dataclass

from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)

NS_PER_S = 1_000_000_000
DURATION_INFINITE_NS = 2**63 - 1  # RMW_DURATION_INFINITE, written as sec 9223372036 nsec 854775807
RECORD_DEPTH = 1000  # subscriber history: DESIGN.md measured depth 10 dropping above ~2 k msg/s
REPLAY_DEPTH = 1000  # volatile publisher history: room for bursts at high --rate
REPLAY_TRANSIENT_LOCAL_DEPTH = 10  # rosbag2's default history for a late-joining subscriber


@dataclass(frozen=True)
class Request:
    """What a recorder or player asks for: the policies that decide compatibility."""

    reliable: bool
    transient_local: bool
    depth: int


def qos_time(nanoseconds):
    """A :class:`QosTime` (sec, nsec) from a duration in ns (rmw's infinite stays infinite)."""
    sec, nsec = divmod(int(nanoseconds), NS_PER_S)
    return QosTime(sec, nsec)


def qos_time_ns(t):
    """Nanoseconds of a :class:`QosTime`, saturating at RMW_DURATION_INFINITE."""
    return min(int(t.sec) * NS_PER_S + int(t.nsec), DURATION_INFINITE_NS)


def qos_from_endpoint(profile):
    """The rosbags :class:`Qos` of an rclpy ``QoSProfile`` (e.g. a ``TopicEndpointInfo``'s).

    Fast DDS does not announce history and depth, so they come as ``unknown`` / 0, which is
    what Jazzy's recorder writes too.
    """
    return Qos(
        QosHistory(int(profile.history)),
        int(profile.depth),
        QosReliability(int(profile.reliability)),
        QosDurability(int(profile.durability)),
        qos_time(profile.deadline.nanoseconds),
        qos_time(profile.lifespan.nanoseconds),
        QosLiveliness(int(profile.liveliness)),
        qos_time(profile.liveliness_lease_duration.nanoseconds),
        bool(profile.avoid_ros_namespace_conventions),
    )


def qos_from_request(request):
    """A :class:`Qos` standing for publishers not seen yet: the policies ``request`` asks for.

    Written as a topic's ``offered_qos_profiles`` when a pre-subscribed topic's first message
    arrives before its publishers' QoS is known; history and depth are ``unknown`` / 0 as for
    discovered publishers, the durations infinite (rmw's defaults) and liveliness automatic.
    """
    infinite = qos_time(DURATION_INFINITE_NS)
    return Qos(QosHistory.UNKNOWN, 0,
               QosReliability.RELIABLE if request.reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if request.transient_local
               else QosDurability.VOLATILE,
               infinite, infinite, QosLiveliness.AUTOMATIC, infinite, False)


def adapt_request_to_offers(offers, depth=RECORD_DEPTH):
    """The subscription that matches every publisher of a topic (rosbag2's rule).

    Parameters
    ----------
    offers : sequence of Qos
        The publishers' profiles.
    depth : int
        Subscription history depth (keep last).

    Returns
    -------
    (Request, list of str)
        The request and warnings for mixed offers (messages of some publishers may then be
        dropped, or latched messages not retrieved).
    """
    offers = list(offers)
    reliable = [q.reliability == QosReliability.RELIABLE for q in offers]
    latched = [q.durability == QosDurability.TRANSIENT_LOCAL for q in offers]
    warnings = []
    if any(reliable) and not all(reliable):
        warnings.append('some but not all publishers are reliable: subscribing best effort')
    if any(latched) and not all(latched):
        warnings.append('some but not all publishers are transient local: subscribing '
                        'volatile, latched messages from before the recording are missed')
    return Request(reliable=bool(offers) and all(reliable),
                   transient_local=bool(offers) and all(latched), depth=depth), warnings


def compatible(request, offer):
    """True when a subscription ``request`` receives from a publisher offering ``offer``."""
    if request.reliable and offer.reliability != QosReliability.RELIABLE:
        return False
    return not (request.transient_local and offer.durability != QosDurability.TRANSIENT_LOCAL)


def adapt_offer_to_recorded(offers):
    """The publisher profile a player offers for a topic recorded with ``offers``.

    Returns ``(Request, recorded)`` where ``recorded`` is the common :class:`Qos` (or None).
    When all recorded publishers offered the same reliability and durability, those are
    replayed (with the recorded deadline, lifespan and liveliness); otherwise, and when nothing
    was recorded, reliable volatile, rosbag2's default publisher offer. History is keep-last
    with the module's replay depths.
    """
    offers = list(offers)
    same = offers and all((q.reliability, q.durability) == (offers[0].reliability,
                                                             offers[0].durability)
                          for q in offers)
    if not same:
        return Request(True, False, REPLAY_DEPTH), None
    latched = offers[0].durability == QosDurability.TRANSIENT_LOCAL
    return (Request(offers[0].reliability != QosReliability.BEST_EFFORT, latched,
                    REPLAY_TRANSIENT_LOCAL_DEPTH if latched else REPLAY_DEPTH), offers[0])


def describe(request):
    """Short text of a request, e.g. ``'reliable, transient local, depth 1000'``."""
    return ', '.join(['reliable' if request.reliable else 'best effort',
                      'transient local' if request.transient_local else 'volatile',
                      f'depth {request.depth}'])

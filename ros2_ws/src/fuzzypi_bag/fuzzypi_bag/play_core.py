"""What ``bag_play`` plays and when, without rclpy (its core).

:func:`played_topics` chooses the topics (and refuses what cannot be played), :class:`StartWhen`
decides when the subscribers that are coming have matched, and :func:`paced` yields the bag's
messages at their original timing, scaled by the rate, read ahead by a thread so that loading a
chunk never delays a due message. The node (:mod:`fuzzypi_bag.play`) owns the publishers.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

from fuzzypi_common.stamps import period_ns, seconds

from .errors import BagError, ConfigError, DefinitionError, UnknownTypeError
from .reader import BagReader, RawMessage
from .topics import CLOCK_TOPIC, message_class

SPIN_S = 0.0003  # busy-wait this close to a deadline: time.sleep overshoots ~0.1 ms
READ_AHEAD = 2000  # messages read ahead of the clock by a thread (a chunk takes up to ~8 ms)


def check_settings(path: str | Path | None, rate: float, start_offset: float) -> None:
    if not path:
        raise ConfigError('no bag given (argument or parameter bag).')
    if not rate > 0:
        raise ConfigError(f'rate must be positive, not {rate}.')
    if start_offset < 0:
        raise ConfigError(f'start_offset must not be negative, not {start_offset}.')


def played_topics(
    bag: BagReader, wanted: Sequence[str], publish_clock: bool, path: str | Path
) -> tuple[dict[str, type], dict[str, str]]:
    """``({topic: message class}, {topic: type not installed here})`` of the topics to play:
    ``wanted`` (empty: every topic of the bag, those of a type not installed left out), without
    a recorded /clock when ``publish_clock``. A wanted topic that is missing or not installed,
    or a bag with no installed type at all, is refused (naming the bag as ``path``)."""
    missing = [t for t in wanted if t not in bag.topics]
    if missing:
        raise ConfigError(f'{path}: no topic(s) {missing} in the bag.')
    names = list(wanted) or sorted(bag.topics)
    if publish_clock:
        names = [t for t in names if t != CLOCK_TOPIC]
    classes: dict[str, type] = {}
    skipped: dict[str, str] = {}
    for topic in names:
        msgtype = bag.topics[topic].msgtype
        try:
            classes[topic] = message_class(msgtype)
        except DefinitionError as exc:
            if wanted:  # asked for by name: say so and stop
                raise UnknownTypeError(
                    f'{path}: topic {topic} has type {msgtype!r}, which is not '
                    'installed here; cannot publish it (select other topics with '
                    '-p topics:=...).'
                ) from exc
            skipped[topic] = msgtype
    if skipped and not classes:
        raise UnknownTypeError(
            f'{path}: no topic of an installed type; not installed here: '
            + ', '.join(f'{t} [{m}]' for t, m in skipped.items())
        )
    return classes, skipped


class StartWhen:
    """When the subscribers that are coming have matched: every publisher has at least
    ``minimum`` subscriptions and as many as the graph shows for its topic, and no count (nor
    the number of nodes: a node appearing may bring subscriptions) has changed for ``settle`` s
    (a recorder of every topic subscribes only once it has seen our publishers)."""

    def __init__(self, minimum: int, settle: float, now: float) -> None:
        self.minimum = minimum
        self.settle = settle
        self._seen: list[tuple[int, int]] = []
        self._changed = now

    def ready(self, counts: Sequence[tuple[int, int]], nodes: int, now: float) -> bool:
        """``counts``: (matched subscriptions, subscribers in the graph) per publisher."""
        seen = [*counts, (nodes, 0)]
        if seen != self._seen:
            self._seen, self._changed = seen, now
        matched = all(m >= max(self.minimum, g) for m, g in counts)
        return matched and now - self._changed >= self.settle


def read_ahead(messages: Iterator, stop: list[bool]) -> Iterator:
    """Iterate ``messages`` from a thread, so loading a chunk never delays a due message."""
    q: queue.Queue = queue.Queue(maxsize=READ_AHEAD)
    end = object()

    def fill() -> None:
        try:
            for item in messages:
                while not stop:
                    try:
                        q.put(item, timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if stop:
                    return
            q.put(end)
        except BagError as exc:  # handed to the playing thread
            q.put(exc)

    thread = threading.Thread(target=fill, name='bag_read_ahead', daemon=True)
    thread.start()
    while not stop:  # a stop ends the reading thread without an `end`: do not wait for one
        try:
            item = q.get(timeout=0.1)
        except queue.Empty:
            continue
        if item is end:
            return
        if isinstance(item, BagError):
            raise item
        yield item


def sleep_until(target: float, stop: list[bool]) -> None:
    """Sleep until ``time.monotonic() >= target`` (or a stop is asked for)."""
    while not stop:
        left = target - time.monotonic()
        if left <= 0:
            return
        if left > SPIN_S:
            time.sleep(min(left - SPIN_S, 0.1))


def paced(
    bag: BagReader,
    topics: Sequence[str],
    start_offset: float,
    rate: float,
    stop: list[bool],
    with_clock: bool,
) -> Iterator[tuple[RawMessage, int | None]]:
    """The messages of ``topics`` from ``start_offset`` s into the bag, each when it is due
    (its log time from the first, divided by ``rate``, on the monotonic clock), until a stop;
    with the bag time to publish on /clock first where it advanced (``with_clock``), else None."""
    start_ns = bag.start_ns + period_ns(start_offset)
    clock_ns = -1
    t0 = None
    for m in read_ahead(bag.raw(topics, start_ns=start_ns), stop):
        if stop:
            return
        if t0 is None:
            t0 = time.monotonic() - seconds(m.log_time - start_ns) / rate
        sleep_until(t0 + seconds(m.log_time - start_ns) / rate, stop)
        tick = None
        if with_clock and m.log_time > clock_ns:
            clock_ns = tick = m.log_time
        yield m, tick

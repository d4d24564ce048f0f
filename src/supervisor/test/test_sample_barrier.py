"""The lockstep supervisor's barrier: a sample is judged once every stream has delivered
what the chain owes for it, from its messages in stamp order, whatever order they came in."""
import itertools

import pytest

from supervisor.core.sample_barrier import SampleBarrier

MS = 1_000_000
PERIODS = {"motor_states": MS, "motor_command": MS, "setpoint": 4 * MS}


def graph_messages(samples: int):
    """What a lockstep graph sends for ``samples`` samples: motor_states and the command
    every ms, the set-point on the 4 ms grid."""
    for t in range(samples):
        yield "motor_states", t * MS
        if t % 4 == 0:
            yield "setpoint", t * MS
        yield "motor_command", t * MS


def judge_all(barrier, arrivals):
    judged = []
    for stream, stamp in arrivals:
        barrier.add(stream, stamp, (stream, stamp))
        while (sample := barrier.next_sample()) is not None and not barrier.missing(sample):
            judged.append((sample, barrier.pop(sample)))
    return judged


def test_a_sample_waits_for_every_stream_it_is_owed():
    barrier = SampleBarrier(dict(PERIODS), "motor_states")
    barrier.add("motor_states", 5 * MS)
    assert barrier.next_sample() == 5 * MS
    # The command for 5 ms and the set-point of its grid point (4 ms) are owed.
    assert barrier.missing(5 * MS) == ["motor_command", "setpoint"]
    barrier.add("setpoint", 4 * MS)
    barrier.add("motor_command", 5 * MS)
    assert barrier.missing(5 * MS) == []


@pytest.mark.parametrize("seed", range(5))
def test_any_arrival_order_judges_the_same_samples_from_the_same_messages(seed):
    import random

    in_order = list(graph_messages(12))
    shuffled = in_order[:]
    # Each stream keeps its own order (one writer each); across streams, anything goes.
    rng = random.Random(seed)
    queues = {name: [m for m in shuffled if m[0] == name] for name in PERIODS}
    shuffled = []
    while any(queues.values()):
        name = rng.choice([n for n, q in queues.items() if q])
        shuffled.append(queues[name].pop(0))
    reference = judge_all(SampleBarrier(dict(PERIODS), "motor_states"), in_order)
    judged = judge_all(SampleBarrier(dict(PERIODS), "motor_states"), shuffled)
    assert [s for s, _ in reference] == [t * MS for t in range(12)]
    assert judged == reference
    for sample, messages in judged:
        stamps = [stamp for stamp, _, _ in messages]
        assert stamps == sorted(stamps) and all(stamp <= sample for stamp in stamps)


def test_a_stalled_stream_is_not_waited_for_until_it_delivers_again():
    barrier = SampleBarrier(dict(PERIODS), "motor_states")
    for stream, stamp in itertools.islice(graph_messages(3), 7):
        barrier.add(stream, stamp)
    while (sample := barrier.next_sample()) is not None and not barrier.missing(sample):
        barrier.pop(sample)
    barrier.add("motor_states", 3 * MS)
    assert barrier.missing(3 * MS) == ["motor_command"]
    barrier.stall(["motor_command"])
    assert barrier.missing(3 * MS) == []
    barrier.pop(3 * MS)
    barrier.add("motor_command", 4 * MS)
    assert "motor_command" not in barrier.stalled


def test_with_the_samples_stalled_time_shown_by_another_stream_goes_on_one_period():
    barrier = SampleBarrier(dict(PERIODS), "motor_states")
    for stream, stamp in graph_messages(2):
        barrier.add(stream, stamp)
    barrier.pop(0)
    barrier.pop(MS)
    assert barrier.next_sample() is None
    barrier.add("setpoint", 4 * MS)
    barrier.stall(["motor_states", "motor_command"])
    assert barrier.next_sample() == 2 * MS


def test_the_sample_stream_must_be_watched():
    with pytest.raises(ValueError, match="sample stream 'motor_states'"):
        SampleBarrier({"setpoint": 4 * MS}, "motor_states")

"""The O(topics) CompletenessTracker against the set-based one it replaced
(completeness_reference.py): the same summaries, final and while recording, on random
recordings with losses, whole lost steps, duplicates, topics running behind, late starts,
episode boundaries, off-grid clocks, lockstep and realtime descriptions, and restarts."""
import random

import pytest

from epuck_sim import ros_contract as rc
from irl_trainer.bags import completeness as cm
from irl_trainer.bags.stamp_runs import StampRuns

from completeness_reference import SetCompletenessTracker

P = 64_000_000
ROBOTS = ["epuck_0", "epuck_1", "epuck_2"]


def _recording(rng: random.Random, restarts: bool) -> list[tuple]:
    """Events ('msg', topic, log_time, stamp) / ('desc', description, log_time) in delivery
    order: per step every sensor of every robot, with per-topic delays (in steps)."""
    n_robots = rng.choice([1, 2, 3])
    robots = ROBOTS[:n_robots]
    mode = rng.choice(["lockstep", "realtime", None])
    episode_steps = rng.choice([7, 15, 40])
    off = rng.random() < 0.15                       # a clock off the period grid
    first_step = rng.choice([0, 0, 12])             # the recorder joined late
    n_steps = rng.randint(30, 120)
    delay = {t: rng.choice([0, 0, 0, 1, 3]) for r in robots for t in rc.robot_topics(r).sensors()}
    timed: list[tuple[float, int, tuple]] = []      # (delivery step, order, event)
    stamp_index, seg_start, episode_left = 0, 0, 0
    seq = 0

    def emit(at: float, event: tuple) -> None:
        nonlocal seq
        seq += 1
        timed.append((at, seq, event))

    for k in range(n_steps):
        if restarts and k > 5 and rng.random() < 0.03:       # the simulator restarted
            stamp_index, episode_left = 0, 0
        if episode_left == 0:
            if stamp_index:
                stamp_index += 1                    # one period skipped at an episode start
            episode_left = episode_steps + 1
            if mode is not None or rng.random() < 0.5:
                desc = rc.build_description("searching", robots, [[0, 0]], (1, 1), 0.25, 0, 0,
                                            0.064, episode_steps,
                                            **{rc.EPISODE_START_STAMP_KEY: stamp_index * P},
                                            **({"mode": mode} if mode else {}))
                emit(k - 0.5 if k >= first_step else first_step - 0.5, ("desc", desc))
        stamp = stamp_index * P + (1234 * (k % 3) if off else 0)
        stamp_index += 1
        episode_left -= 1
        if k < first_step:
            continue
        for r in robots:
            whole_step_lost = rng.random() < 0.05
            for topic in rc.robot_topics(r).sensors():
                if whole_step_lost or rng.random() < 0.04:
                    continue
                copies = 2 if rng.random() < 0.03 else 1
                for _ in range(copies):
                    emit(k + delay[topic], ("msg", topic, stamp))
            if rng.random() < 0.9:
                emit(k + 0.2, ("msg", f"/{r}/cmd_vel", None))
    timed.sort(key=lambda e: (e[0], e[1]))
    return [ev + (i,) for i, (_, _, ev) in enumerate(timed)]


def _feed(tr, events, compact_every: int = 0, horizon: int = 0) -> list[dict]:
    """Apply the events; returns the summaries (final=False) taken along the way."""
    progress = []
    for n, ev in enumerate(events):
        if ev[0] == "desc":
            tr.on_description(ev[1], ev[2])
        else:
            _, topic, stamp, t = ev
            tr.on_message(topic, t, stamp if tr.is_stamped(topic) else None)
        if n % 97 == 0:
            progress.append(tr.summary(final=False))
        if compact_every and n % compact_every == 0:
            tr.compact(horizon)
    return progress


@pytest.mark.parametrize("seed", range(60))
def test_same_summaries_as_the_set_based_tracker(seed):
    rng = random.Random(seed)
    events = _recording(rng, restarts=seed % 3 == 0)
    topics = rc.recorded_topics(ROBOTS)
    old, new = SetCompletenessTracker(topics), cm.CompletenessTracker(topics)
    assert _feed(new, events) == _feed(old, events)
    assert new.summary() == old.summary()
    assert [r.to_dict() for r in new.restarts] == [r.to_dict() for r in old.restarts]


@pytest.mark.parametrize("seed", range(20))
def test_compaction_gives_the_same_final_summary(seed):
    """Settling steps older than a horizon longer than any topic's delay changes nothing."""
    rng = random.Random(1000 + seed)
    events = _recording(rng, restarts=False)
    topics = rc.recorded_topics(ROBOTS)
    old, new = SetCompletenessTracker(topics), cm.CompletenessTracker(topics)
    _feed(old, events)
    _feed(new, events, compact_every=25, horizon=12 * P)
    assert new.summary() == old.summary()


def test_stamp_runs_is_a_set():
    rng = random.Random(7)
    for _ in range(300):
        runs, ref = StampRuns(1000), set()
        for _ in range(rng.randint(0, 50)):
            t = (max(ref) + rng.choice([1, 3, 5, 5, -5, 7])) if ref and rng.random() < 0.6 \
                else rng.randint(0, 2500)
            assert runs.add(t) == (t not in ref)
            ref.add(t)
            if rng.random() < 0.1:
                cut = rng.randint(0, 2500)
                assert runs.drop_below(cut) == sum(1 for x in ref if x < cut)
                ref = {x for x in ref if x >= cut}
        assert list(runs) == sorted(ref) and len(runs) == len(ref)
        assert all(f // 1000 == last // 1000 for f, last in zip(runs.firsts, runs.lasts))
        lo, hi = sorted(rng.sample(range(-10, 2600), 2))
        assert runs.count(lo, hi) == sum(1 for x in ref if lo <= x <= hi)
        origin, period = rng.randint(0, 9), rng.choice([1, 2, 5, 7])
        assert runs.off_grid(lo, hi, origin, period) == any(
            (x - origin) % period for x in ref if lo <= x <= hi)
    on_grid = StampRuns()
    for k in range(10_000):
        on_grid.add(k * P)
    assert on_grid.runs == 1 and len(on_grid) == 10_000

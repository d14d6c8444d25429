"""FaultyPipe: seeded loss, duplication, reordering, latency with jitter, silence."""
import pytest

from sitl_mock.faults import FaultSettings, FaultyPipe


def run(settings, n=2000, seed="s", dt=0.001):
    got = []
    pipe = FaultyPipe(got.append, seed, settings)
    t = 0.0
    times = {}
    for i in range(n):
        data = i.to_bytes(4, "little")
        times[data] = t
        pipe.offer(data, t)
        t += dt
        pipe.run_due(t)
    pipe.run_due(t + 10.0)
    return got, pipe


def test_perfect_link_delivers_everything_in_order():
    got, pipe = run(FaultSettings(), n=100)
    assert [int.from_bytes(d, "little") for d in got] == list(range(100))
    assert pipe.stats.delivered == 100 and pipe.next_due() is None


def test_loss_rate_and_seed_determinism():
    a, pa = run(FaultSettings(loss=0.2))
    b, _ = run(FaultSettings(loss=0.2))
    c, _ = run(FaultSettings(loss=0.2), seed="other")
    assert a == b and a != c
    assert 0.17 < pa.stats.dropped / 2000 < 0.23
    assert len(a) == 2000 - pa.stats.dropped


def test_duplication():
    got, pipe = run(FaultSettings(duplicate=0.1))
    assert len(got) == 2000 + pipe.stats.duplicated
    assert 150 < pipe.stats.duplicated < 250
    assert len(set(got)) == 2000


def test_reordering_lets_later_datagrams_overtake():
    got, pipe = run(FaultSettings(reorder=0.1, reorder_hold_ms=20))
    seq = [int.from_bytes(d, "little") for d in got]
    assert sorted(seq) == list(range(2000)) and seq != sorted(seq)
    assert pipe.stats.reordered > 100


def test_latency_and_jitter_bounds():
    deliveries = []
    clock = {"t": 0.0}
    pipe = FaultyPipe(lambda d: deliveries.append(clock["t"]), "j",
                      FaultSettings(latency_ms=50, jitter_ms=10))
    for _ in range(200):
        pipe.offer(b"x", 0.0)
    assert pipe.next_due() >= 0.040
    for step in range(1, 1000):
        clock["t"] = step * 0.0001
        pipe.run_due(clock["t"])
    assert len(deliveries) == 200
    assert 0.040 - 1e-9 <= min(deliveries) and max(deliveries) <= 0.060 + 1e-4
    assert max(deliveries) - min(deliveries) > 0.01  # jitter really varies


def test_silent_drops_everything():
    got, pipe = run(FaultSettings(silent=True), n=50)
    assert got == [] and pipe.stats.dropped == 50


def test_clear_forgets_queued():
    got = []
    pipe = FaultyPipe(got.append, "c", FaultSettings(latency_ms=10))
    pipe.offer(b"a", 0.0)
    pipe.clear()
    pipe.run_due(1.0)
    assert got == []


@pytest.mark.parametrize("bad", [dict(loss=1.5), dict(duplicate=-0.1), dict(latency_ms=-1)])
def test_settings_validated(bad):
    with pytest.raises(ValueError):
        FaultSettings(**bad)

"""What an auction peer's repeats owe the others: a state goes out again only while a peer
still at its step lacks it, and an acknowledgement goes out once, with the first repeat."""

from agents.peer import Ledger, owing
from base.messages import Bids


def test_a_state_is_repeated_until_every_peer_at_its_step_has_acknowledged_it():
    ledger = Ledger("obs1")
    mine = Bids("obs1", 5, offered=True, claimed=True, done=True, heard=["obs2", "obs3"])
    ledger.on_bids("", Bids("obs2", 5, offered=True, heard=[]))
    ledger.on_bids("", Bids("obs3", 5, offered=True, done=True, heard=["obs1"]))
    assert owing("obs1", mine, None, ["obs2", "obs3"], ledger) == "repeat"  # obs2 lacks it
    ledger.on_bids("", Bids("obs2", 5, offered=True, done=True, heard=["obs1"]))
    assert owing("obs1", mine, None, ["obs2", "obs3"], ledger) == "ack"  # ours not out yet
    assert owing("obs1", mine, mine, ["obs2", "obs3"], ledger) is None  # it went out: done


def test_a_state_not_done_is_repeated_and_a_peer_at_a_later_step_needs_nothing():
    ledger = Ledger("obs1")
    mine = Bids("obs1", 5, offered=True)
    ledger.on_bids("", Bids("obs2", 5, offered=True, done=True, heard=["obs1"]))
    assert owing("obs1", mine, mine, ["obs2"], ledger) == "repeat"  # our claim is to come
    ledger.on_bids("", Bids("obs2", 6, offered=True))  # obs2 has moved on without it
    assert owing("obs1", mine, mine, ["obs2"], ledger) is None
    assert owing("obs1", mine, None, [], ledger) is None  # alone: nobody to tell


def test_a_wait_on_a_peer_whose_process_dies_ends_once_it_counts_as_gone():
    """Its token goes, and GONE_AFTER later the robot is gone: the wait for its bid ends then,
    not at the wait's bound. With a single other peer nothing else would wake it: its repeats
    (which also wake a wait) never come."""
    import queue
    import threading

    from conftest import LAUNCH

    from agents.peer import Peer, Talk
    from base.launchfile import load

    peer = Peer(None, load(LAUNCH / "navlab-auction.toml"), "obs1", queue.Queue())  # type: ignore[arg-type]
    peer.wait_bound = 600.0  # only a wait that misses the loss would reach it
    for robot in ("obs1", "obs2", "actor"):
        peer._alive(robot, True)
    talk = Talk(peer, 7, ["obs1", "obs2"], None)  # type: ignore[arg-type]
    heard: list[dict] = []
    waiting = threading.Thread(
        target=lambda: heard.append(talk._wait(["obs2"], lambda s: s.offered, "bid")),
        daemon=True,
    )
    waiting.start()
    peer._alive("obs2", False)  # what the bus's liveliness callback says when it dies
    waiting.join(60.0)
    assert not waiting.is_alive(), "the wait did not end when obs2 came to count as gone"
    assert heard == [{}] and "obs2" in peer.reports.gone


def test_a_state_of_a_step_far_ahead_is_refused_and_forgets_nothing():
    """One decodable state of a step no live peer can be at (each step waits for every live
    peer): refused and counted, so this step's states stay and our repeats still go to its
    robot. Heard before we had a step (rejoining), it is forgotten once we have one."""
    for first_step in (True, False):
        ledger = Ledger("obs1")
        if first_step:
            ledger.at(7)
        ledger.on_bids("", Bids("obs2", 7, offered=True))
        ledger.on_bids("", Bids("obs3", 7, offered=True))
        ledger.on_bids("", Bids("obs3", 2**62))
        if not first_step:
            ledger.at(7)
        assert ledger.state("obs2", 7) is not None or not first_step
        assert all(step <= 9 for _, step in ledger.states)
        mine = Bids("obs1", 7, offered=True)  # not done: owed to everyone at step 7
        ledger.on_bids("", Bids("obs3", 7, offered=True, claimed=True))
        assert owing("obs1", mine, mine, ["obs3"], ledger) == "repeat"
        assert ledger.refused == (1 if first_step else 0)


def test_asking_for_late_reports_never_takes_a_step_past_its_deadline():
    """Robots alive but silent (hung agents): each is asked for its report, but the asks fit
    in what is left of the wait; they once took 0.2 s each past it."""
    import queue
    import time

    from conftest import LAUNCH

    from agents.peer import Peer
    from base.launchfile import load

    asked: list[float] = []

    class Silent:
        def fetch(self, _key, _kind, timeout):
            asked.append(timeout)
            time.sleep(timeout)  # nobody answers
            return None

    config = load(LAUNCH / "navlab-auction.toml")
    peer = Peer(Silent(), config, "obs1", queue.Queue())  # type: ignore[arg-type]
    robots = [r.id for r in config.robots if r.id != "obs1"]
    for robot in robots:
        peer.reports.on_alive(robot, True)
    bound = config.wall_step + 0.3  # room for one round of asks, not for all of them
    assert peer.gather(7, robots, bound) == {}
    assert sum(asked) <= bound

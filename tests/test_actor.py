import numpy as np
from conftest import grid

from coordinator.actor import actor_move, cloud_rank
from coordinator.planning import Graph, arc_costs


def test_the_cloud_grows_fifo_from_the_goal_in_adjacent_order():
    rank = cloud_rank((3, 3), (1, 1))
    assert rank[1, 1] == 0
    assert [rank[0, 1], rank[2, 1], rank[1, 0], rank[1, 2]] == [1, 2, 3, 4]
    assert sorted(rank.ravel().tolist()) == list(range(9))


def test_nma_waits_until_a_route_exists_and_then_takes_it():
    known = grid("""
        ...??
        ...??
    """)
    graph = Graph(arc_costs(known, "actor"))
    assert actor_move(graph, (0, 0), (0, 4), policy="NMA", method="heap") == (None, None)
    open_ = grid("""
        .....
        .....
    """)
    destination, path = actor_move(
        Graph(arc_costs(open_, "actor")), (0, 0), (0, 4), policy="NMA", method="heap"
    )
    assert destination == (0, 4) and path is not None and path.cost == 4.0


def test_ma_heads_for_the_explored_cell_nearest_the_goal_that_it_can_reach():
    known = grid("""
        ...#.??
        ...#.??
        .....??
    """)
    # ⟨1, 5⟩ is explored and nearest the goal but only reachable round the wall
    destination, path = actor_move(
        Graph(arc_costs(known, "actor")), (0, 0), (0, 6), policy="MA", method="heap"
    )
    assert destination == (0, 4)
    assert path is not None and path.cells[-1] == (0, 4)
    walled = grid("""
        ...#.??
        ...#.??
        ...#.??
    """)
    destination, _ = actor_move(
        Graph(arc_costs(walled, "actor")), (0, 0), (0, 6), policy="MA", method="heap"
    )
    assert destination == (0, 2)  # the cells beyond the wall are out of its reach


def test_an_actor_on_an_observers_path_steps_aside_even_under_nma():
    known = grid("""
        ...??
        ...??
    """)
    avoid = np.zeros(known.shape, dtype=bool)
    avoid[0, :] = True
    destination, path = actor_move(
        Graph(arc_costs(known, "actor")), (0, 1), (0, 4), policy="NMA", method="heap", avoid=avoid
    )
    assert destination == (1, 2) and path is not None and path.next_cell in {(1, 1), (0, 2)}

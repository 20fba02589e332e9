"""Classical references for the learned agents."""

from __future__ import annotations

from collections import deque

from navlab.envs.gridworld import MOVES, Cell, GridWorld


def bfs_shortest_path(env: GridWorld, through_cliff: bool = False) -> list[Cell] | None:
    """The shortest start→goal path on a grid world by breadth-first search.

    Obstacles are never entered. Cliff cells are avoided unless ``through_cliff`` (entering one
    sends the agent back to start, so no shortest path uses it anyway).

    Returns:
        The cells from start to goal inclusive (length − 1 = number of steps), or ``None`` when the
        goal cannot be reached.
    """
    blocked = {"#"} if through_cliff else {"#", "C"}
    prev: dict[Cell, Cell | None] = {env.start: None}
    queue = deque([env.start])
    while queue:
        cell = queue.popleft()
        if cell == env.goal:
            path = [cell]
            while prev[path[-1]] is not None:
                path.append(prev[path[-1]])  # type: ignore[arg-type]
            return path[::-1]
        for dr, dc in MOVES:
            nxt = (cell[0] + dr, cell[1] + dc)
            if not (0 <= nxt[0] < env.n_rows and 0 <= nxt[1] < env.n_cols):
                continue
            if nxt in prev or env.kind(nxt) in blocked:
                continue
            prev[nxt] = cell
            queue.append(nxt)
    return None

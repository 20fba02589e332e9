"""GridWorld: the tabular world of Tu & Juang (2023), §3 and §5.1, built from a text map.

Map symbols (one character per cell, one line per row)::

    S  start            G  goal (reward ``goal``, episode ends)
    #  obstacle         the paper's gray block: reward ``obstacle``, episode ends
    C  cliff            reward ``cliff``, the agent goes back to start, the episode goes on (Fig. 15)
    .  free             reward ``step``

Actions: ``0`` up, ``1`` down, ``2`` left, ``3`` right. A move off the grid leaves the agent where it
is and costs ``step``. The reward of a transition is that of the cell entered (the goal's +100
replaces the step cost rather than adding to it).

Observation: ``Discrete(n_rows * n_cols)``, the index ``row * n_cols + col`` of the agent's cell
(row 0 is the top line of the map). Obstacle cells are states that are never occupied.

Registered as ``gymnasium.make("navlab/GridWorld-v0", map_name="cliff_world")`` (any map in
``data/maps/``); ``render()`` works before ``reset()`` (it draws the agent on the start cell).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from navlab.envs import _validate as check

SYMBOLS = {"S": "start", "G": "goal", "#": "obstacle", "C": "cliff", ".": "free"}
ACTIONS = ("up", "down", "left", "right")
# (d_row, d_col) per action, in the order above
MOVES: tuple[tuple[int, int], ...] = ((-1, 0), (1, 0), (0, -1), (0, 1))
Cell = tuple[int, int]


class MapError(ValueError):
    """A malformed map. ``line`` and ``column`` are 1-based, or ``None`` for whole-map errors."""

    def __init__(self, message: str, line: int | None = None, column: int | None = None):
        where = ""
        if line is not None:
            where = f"line {line}" + (f", column {column}" if column is not None else "") + ": "
        super().__init__(f"{where}{message}")
        self.line = line
        self.column = column


@dataclass(frozen=True)
class GridRewards:
    """Reward rules (Tu & Juang 2023, §3.7 and §5.1); the defaults are the paper's.

    Attributes:
        step: reward of an ordinary move (including a bump into the border).
        obstacle: reward for entering an obstacle cell; the episode then ends.
        goal: reward for entering the goal; the episode then ends.
        cliff: reward for entering a cliff cell; the agent is put back at the start.
    """

    step: float = -1.0
    obstacle: float = -200.0
    goal: float = 100.0
    cliff: float = -100.0

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
                    or not np.isfinite(value):
                raise ValueError(f"reward {name!r} (GridRewards.{name}) must be a finite number, got {value!r}")


def parse_map(text: str) -> list[str]:
    """Validate a text map and return its rows.

    Leading and trailing blank lines and trailing whitespace on each line are ignored.

    Raises:
        MapError: naming the line and column of an unknown symbol, a ragged row, a second start or
            goal; or saying that the map is empty or has no start or no goal.
    """
    lines = text.splitlines()
    first = 0
    while first < len(lines) and not lines[first].strip():
        first += 1
    rows: list[tuple[int, str]] = []  # (1-based line number, row text)
    for number, line in enumerate(lines[first:], start=first + 1):
        rows.append((number, line.rstrip()))
    while rows and not rows[-1][1]:
        rows.pop()
    if not rows:
        raise MapError("the map is empty")
    width = len(rows[0][1])
    found: dict[str, tuple[int, int]] = {}
    for number, row in rows:
        if len(row) != width:
            raise MapError(
                f"ragged row: {len(row)} cells where line {rows[0][0]} has {width}",
                line=number, column=min(len(row), width) + 1,
            )
        for col, ch in enumerate(row, start=1):
            if ch not in SYMBOLS:
                raise MapError(
                    f"unknown symbol {ch!r}; allowed: " + ", ".join(f"{k!r} {v}" for k, v in SYMBOLS.items()),
                    line=number, column=col,
                )
            if ch in "SG":
                if ch in found:
                    pl, pc = found[ch]
                    raise MapError(
                        f"second {SYMBOLS[ch]} {ch!r} (the first is at line {pl}, column {pc})",
                        line=number, column=col,
                    )
                found[ch] = (number, col)
    for ch in "SG":
        if ch not in found:
            raise MapError(f"the map has no {SYMBOLS[ch]} {ch!r}")
    return [row for _, row in rows]


class GridWorld(gym.Env):
    """A grid world from a text map (see the module docstring for symbols, actions, rewards).

    Args:
        rows: the map, one string per row (validated with :func:`parse_map`); ``None`` loads the
            shipped map ``map_name``.
        rewards: the reward rules; the paper's by default.
        max_steps: episodes are truncated after this many steps (an integer >= 1; default
            ``4 * n_cells``).
        render_mode: ``"rgb_array"`` or ``None``.
        name: a label used in plots (default: ``map_name`` or ``"grid"``).
        map_name: a map of ``data/maps/`` (``cliff_world``, ``environment_1``, ``environment_2``),
            used when ``rows`` is ``None`` (the default then is ``cliff_world``).

    Spaces: ``action_space = Discrete(4)`` (0 up, 1 down, 2 left, 3 right);
    ``observation_space = Discrete(n_rows * n_cols)`` (the agent's cell index).
    Reward: that of the cell entered (:class:`GridRewards`). Episode end: terminated on the goal or
    an obstacle; truncated after ``max_steps`` steps. ``step()`` raises ``ValueError`` for anything
    but an integer action 0..3.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 8}

    def __init__(
        self,
        rows: Sequence[str] | None = None,
        rewards: GridRewards | None = None,
        max_steps: int | None = None,
        render_mode: str | None = None,
        name: str | None = None,
        map_name: str | None = None,
    ):
        if rows is None:
            map_name = map_name or "cliff_world"
            rows = load_map(map_name)
        elif map_name is not None:
            raise TypeError("give either rows or map_name, not both")
        if isinstance(rows, str):
            raise TypeError("rows must be a sequence of row strings; use GridWorld.from_text for a map string")
        self.rows = parse_map("\n".join(rows))
        self.n_rows, self.n_cols = len(self.rows), len(self.rows[0])
        self.rewards = rewards if rewards is not None else GridRewards()
        if not isinstance(self.rewards, GridRewards):
            raise TypeError(f"rewards must be a GridRewards, got {type(self.rewards).__name__}")
        n_cells = self.n_rows * self.n_cols
        self.max_steps = (check.integer("GridWorld", "max_steps", max_steps, low=1)
                          if max_steps is not None else 4 * n_cells)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}")
        self.render_mode = render_mode
        self.name = name if name is not None else (map_name or "grid")
        self.observation_space = spaces.Discrete(n_cells)
        self.action_space = spaces.Discrete(len(ACTIONS))
        self.start = self._find("S")
        self.goal = self._find("G")
        # flat cell kinds for a fast step(): one of "S G # C ."
        self._kind = [ch for row in self.rows for ch in row]
        self._agent = self.start
        self._steps = 0
        self.path: list[Cell] = [self.start]
        # what render() draws besides the map and the agent (set them freely)
        self.render_path = True
        self.render_q: np.ndarray | None = None  # an (n_states, 4) Q-table to overlay

    # --- constructors -------------------------------------------------------------------------
    @classmethod
    def from_text(cls, text: str, rewards: GridRewards | None = None, max_steps: int | None = None,
                  render_mode: str | None = None, name: str = "grid") -> "GridWorld":
        """Build from a map string (see the module docstring)."""
        return cls(parse_map(text), rewards=rewards, max_steps=max_steps, render_mode=render_mode, name=name)

    @classmethod
    def from_file(cls, path: str | Path, rewards: GridRewards | None = None, max_steps: int | None = None,
                  render_mode: str | None = None) -> "GridWorld":
        """Build from a map file; errors name the file as well as the line and column."""
        path = Path(path)
        try:
            return cls.from_text(path.read_text(), rewards=rewards, max_steps=max_steps,
                                 render_mode=render_mode, name=path.stem)
        except MapError as err:
            raise MapError(f"{path}: {err}") from None

    # --- helpers --------------------------------------------------------------------------------
    def _find(self, symbol: str) -> Cell:
        for r, row in enumerate(self.rows):
            c = row.find(symbol)
            if c >= 0:
                return (r, c)
        raise MapError(f"no {symbol!r}")  # parse_map guarantees this does not happen

    @property
    def agent_cell(self) -> Cell:
        """The agent's ``(row, col)``."""
        return self._agent

    @property
    def n_states(self) -> int:
        return self.n_rows * self.n_cols

    def state_of(self, cell: Cell) -> int:
        """Observation index of a ``(row, col)`` cell."""
        return cell[0] * self.n_cols + cell[1]

    def cell_of(self, state: int) -> Cell:
        """``(row, col)`` of an observation index."""
        return divmod(int(state), self.n_cols)

    def kind(self, cell: Cell) -> str:
        """The map symbol at ``cell``."""
        return self.rows[cell[0]][cell[1]]

    def move(self, cell: Cell, action: int) -> tuple[Cell, float, bool, str]:
        """The model of one transition, without changing the env.

        Returns ``(next_cell, reward, terminated, event)`` with ``event`` one of ``"move"``,
        ``"border"``, ``"goal"``, ``"obstacle"``, ``"cliff"``. After ``"cliff"`` the next cell is the start.
        """
        dr, dc = MOVES[action]
        r, c = cell[0] + dr, cell[1] + dc
        if not (0 <= r < self.n_rows and 0 <= c < self.n_cols):
            return cell, self.rewards.step, False, "border"
        k = self._kind[r * self.n_cols + c]
        if k == "G":
            return (r, c), self.rewards.goal, True, "goal"
        if k == "#":
            return (r, c), self.rewards.obstacle, True, "obstacle"
        if k == "C":
            return self.start, self.rewards.cliff, False, "cliff"
        return (r, c), self.rewards.step, False, "move"

    def transition_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`move` for every (state, action) at once, for compiled training loops.

        Returns ``(next_state, reward, terminated, shown)``, each of shape ``(n_states, 4)``: the next
        observation index, the reward (float64, the same values :meth:`step` returns), whether the move ends
        the episode, and the cell the path shows on the way (the cliff cell before the jump back to start, else
        ``next_state``). Rows of terminal cells are filled as from any cell; an episode never leaves them.
        """
        n = self.n_states
        nxt, rew = np.zeros((n, 4), np.int64), np.zeros((n, 4), np.float64)
        term, shown = np.zeros((n, 4), bool), np.zeros((n, 4), np.int64)
        for s in range(n):
            cell = self.cell_of(s)
            for a in range(4):
                to, r, t, event = self.move(cell, a)
                nxt[s, a], rew[s, a], term[s, a] = self.state_of(to), float(r), t
                dr, dc = MOVES[a]
                shown[s, a] = self.state_of((cell[0] + dr, cell[1] + dc)) if event == "cliff" else nxt[s, a]
        return nxt, rew, term, shown

    def restore_episode(self, path: list[Cell], steps: int) -> None:
        """Leave the env as :meth:`step` would have after an episode of ``steps`` steps that showed ``path`` (its
        cells from the start, a cliff cell included before the jump back): the agent at the last cell."""
        self.path = list(path)
        self._agent = self.path[-1]
        self._steps = int(steps)

    # --- Gymnasium API ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._agent = self.start
        self._steps = 0
        self.path = [self.start]
        return self.state_of(self._agent), {"cell": self._agent}

    def step(self, action):
        a = check.discrete_action(self.action_space, action, "0 up, 1 down, 2 left, 3 right")
        nxt, reward, terminated, event = self.move(self._agent, a)
        if event == "cliff":  # the path shows the cliff cell, then the jump back to start
            dr, dc = MOVES[a]
            self.path.append((self._agent[0] + dr, self._agent[1] + dc))
        self._agent = nxt
        self.path.append(nxt)
        self._steps += 1
        truncated = not terminated and self._steps >= self.max_steps
        return self.state_of(nxt), float(reward), terminated, truncated, {"cell": nxt, "event": event}

    def render(self):
        """An ``(H, W, 3)`` uint8 image of the map, the agent, the path of this episode (unless
        ``render_path`` is False) and, when ``render_q`` holds a Q-table, its values and greedy arrows."""
        if self.render_mode != "rgb_array":
            return None
        from navlab.envs.gridworld_draw import render_frame  # matplotlib only when drawing

        return render_frame(self)

    def params(self) -> dict[str, Any]:
        """Everything that defines this env (for records and pretrained checks); the rewards are
        every field of :class:`GridRewards`."""
        return {"rows": list(self.rows), "rewards": asdict(self.rewards), "max_steps": self.max_steps}


def map_names() -> list[str]:
    """The maps shipped in ``data/maps/`` (file stems)."""
    from navlab.paths import data_path

    return sorted(p.stem for p in Path(data_path("maps")).glob("*.txt"))


def load_map(name: str) -> list[str]:
    """The rows of the shipped map ``name`` (see :func:`map_names`), validated."""
    from navlab.paths import data_path

    names = map_names()
    if name not in names:
        raise ValueError(f"unknown map_name {name!r}; shipped maps: {', '.join(names)}")
    path = Path(data_path("maps", f"{name}.txt"))
    try:
        return parse_map(path.read_text())
    except MapError as err:
        raise MapError(f"{path}: {err}") from None

"""The grid-world path-planning environment of the paper's section 2, single and batched.

`GridPathEnv` is the gymnasium environment (registered as ``clars/GridPath-v0``); `VecGridPath`
steps many independent copies of one map with numpy array operations and is what training uses.
Both call the same transition kernel, `_transition`, so they cannot drift apart.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np

from clars.envs.mapfile import load_map
from clars.envs.oracle import components
from clars.errors import ClarsError

EMPTY, OBSTACLE, AGENT, GOAL = 0, 1, 2, 3
CHANNEL_CODES = (OBSTACLE, AGENT, GOAL)  # one 0/1 plane per non-empty code, in this order (the CNN, OneHotPlanes)
ACTION_NAMES = ("up", "down", "left", "right")
MOVES = np.array([[-1, 0], [1, 0], [0, -1], [0, 1]], dtype=np.int16)

class TaskError(ClarsError):
    """A start or goal that is off the map, on an obstacle, or unreachable."""


@dataclass(frozen=True)
class Rewards:
    """The extrinsic reward of section 2: -λ1 on collision, +λ2 at the goal, -λ3 for a move."""

    collision_penalty: float = 1.0  # λ1
    goal_reward: float = 1.0  # λ2
    step_penalty: float = 0.01  # λ3


def _transition(blocked, agent, goal, actions, rewards: Rewards):
    """Move every agent one cell; return (next_agent, reward, terminated, success, collided).

    A move off the map or into an obstacle is a collision: the agent stays where it was and the
    episode ends (the paper's "invalid actions terminate the episode").
    """
    target = agent + MOVES[actions]
    height, width = blocked.shape
    inside = (target[:, 0] >= 0) & (target[:, 0] < height) & (target[:, 1] >= 0) & (target[:, 1] < width)
    rows = np.where(inside, target[:, 0], 0)
    cols = np.where(inside, target[:, 1], 0)
    collided = ~inside | blocked[rows, cols]
    next_agent = np.where(collided[:, None], agent, target).astype(np.int16)
    success = ~collided & np.all(next_agent == goal, axis=1)
    reward = np.where(
        collided, -rewards.collision_penalty, np.where(success, rewards.goal_reward, -rewards.step_penalty)
    ).astype(np.float32)
    return next_agent, reward, collided | success, success, collided


class TaskSampler:
    """Draws (start, goal) pairs uniformly: start from the free cells, goal from the other free cells
    of the start's connected region. Vectorized, so a thousand resets cost one numpy call."""

    def __init__(self, blocked: np.ndarray):
        self.regions = labels = components(blocked)  # connected-region label per cell, -1 on obstacles
        cells = np.argwhere(labels >= 0)
        comp = labels[cells[:, 0], cells[:, 1]]
        order = np.argsort(comp, kind="stable")
        self.cells = cells[order].astype(np.int16)
        comp = comp[order]
        sizes = np.bincount(comp)
        self.offset = (np.cumsum(sizes) - sizes)[comp]  # first index of each cell's region
        self.size = sizes[comp]
        self.eligible = np.flatnonzero(self.size >= 2)  # a start needs a distinct reachable goal
        if len(self.eligible) == 0:
            raise TaskError("map has no two connected free cells: no task can be drawn")

    def sample(self, rng: np.random.Generator, n: int):
        start = self.eligible[rng.integers(len(self.eligible), size=n)]
        k = rng.integers(self.size[start] - 1)  # one of the other cells of the same region
        rank = start - self.offset[start]
        goal = self.offset[start] + k + (k >= rank)
        return self.cells[start], self.cells[goal]


def validate_task(blocked: np.ndarray, start, goal, regions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Check a fixed task: both cells on the map, free, distinct and in one region of ``regions``
    (the map's `oracle.components`)."""
    start, goal = np.array(start, dtype=np.int16), np.array(goal, dtype=np.int16)  # copies, never views
    height, width = blocked.shape
    for name, cell in (("start", start), ("goal", goal)):
        if cell.shape != (2,) or not (0 <= cell[0] < height and 0 <= cell[1] < width):
            raise TaskError(f"{name} {tuple(cell.tolist())} is outside the {height}x{width} map")
        if blocked[cell[0], cell[1]]:
            raise TaskError(f"{name} {tuple(cell.tolist())} is an obstacle cell")
    if np.array_equal(start, goal):
        raise TaskError(f"start and goal are the same cell {tuple(start.tolist())}")
    if regions[start[0], start[1]] != regions[goal[0], goal[1]]:
        raise TaskError(f"goal {tuple(goal.tolist())} is not reachable from start {tuple(start.tolist())}")
    return start, goal


def label_matrix(blocked: np.ndarray, agent, goal) -> np.ndarray:
    """The paper's L×W state: EMPTY/OBSTACLE/AGENT/GOAL codes as int8."""
    grid = blocked.astype(np.int8)  # EMPTY=0, OBSTACLE=1
    grid[goal[0], goal[1]] = GOAL
    grid[agent[0], agent[1]] = AGENT
    return grid


class GridPathEnv(gym.Env):
    """
    ## Description

    Path planning on a static 2D warehouse grid (Path Planning in Sparse Reward Environments,
    Algorithms 2026, section 2). The agent starts on a random free cell and must reach a random goal
    cell of the same connected region, moving one cell per step. The map is one of the eight
    warehouse layouts in ``maps/`` or any MovingAI ``.map`` file.

    ## Action Space

    `Discrete(4)`: 0 up (row - 1), 1 down (row + 1), 2 left (col - 1), 3 right (col + 1).

    ## Observation

    The L×W label matrix, a `Box(0, 3, (L, W), int8)`: 0 empty, 1 obstacle, 2 agent, 3 goal.
    Row 0 is the top of the map.

    ## Rewards

    -λ1 (``collision_penalty``, default 1.0) for a move into an obstacle or off the map,
    +λ2 (``goal_reward``, default 1.0) for reaching the goal, and -λ3 (``step_penalty``, default
    0.01) for any other move. The reproduction's values are in ``workflow/config.yaml``.

    ## Termination

    Terminated on a collision (the agent does not move) or on reaching the goal; truncated after
    ``max_steps`` steps (default 5 × the longer side of the map).

    ## Starting state

    Start and goal are drawn uniformly from the env's ``np_random`` at every reset, start ≠ goal and
    both in one connected free region; ``reset(options={"start": (r, c), "goal": (r, c)})`` fixes
    the task instead (validated: a wall cell, an off-map cell or an unreachable goal is an error).

    ## Registered Configurations

    * ``clars/GridPath-v0``: pass ``map=`` a layout name (``blank``, ``rectangular``, ``fishbone``,
      ``chevron``, ``discrete_cross_aisle``, ``diagonal_cross_aisle``, ``flying_v``, ``leaf``) or a
      path to a ``.map`` file.
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "render_fps": 8}

    def __init__(
        self,
        map: str | Path = "fishbone",  # noqa: A002 - the gymnasium.make keyword the users see
        collision_penalty: float = 1.0,
        goal_reward: float = 1.0,
        step_penalty: float = 0.01,
        max_steps: int | None = None,
        render_mode: str | None = None,
    ):
        self.map_name, self.blocked = load_map(map)
        height, width = self.blocked.shape
        self.rewards = Rewards(collision_penalty, goal_reward, step_penalty)
        self.max_steps = int(max_steps or 5 * max(height, width))
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, not {render_mode!r}")
        self.render_mode = render_mode
        self.observation_space = gym.spaces.Box(EMPTY, GOAL, shape=(height, width), dtype=np.int8)
        self.action_space = gym.spaces.Discrete(4)
        self.sampler = TaskSampler(self.blocked)
        self.agent = self.goal = None
        self.steps = 0

    def _obs(self):
        return label_matrix(self.blocked, self.agent, self.goal)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if options and ("start" in options or "goal" in options):
            if "start" not in options or "goal" not in options:
                raise TaskError("options must give both 'start' and 'goal'")
            self.agent, self.goal = validate_task(self.blocked, options["start"], options["goal"], self.sampler.regions)
        else:
            starts, goals = self.sampler.sample(self.np_random, 1)
            self.agent, self.goal = starts[0], goals[0]
        self.steps = 0
        return self._obs(), {}

    def step(self, action):
        if self.agent is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an integer in 0..3 (up, down, left, right), not {action!r}")
        next_agent, reward, terminated, success, collided = _transition(
            self.blocked, self.agent[None], self.goal, np.array([int(action)]), self.rewards
        )
        self.agent = next_agent[0]
        self.steps += 1
        terminated = bool(terminated[0])
        truncated = not terminated and self.steps >= self.max_steps
        info = {"success": bool(success[0]), "collision": bool(collided[0])}
        return self._obs(), float(reward[0]), terminated, truncated, info

    def render(self):
        if self.render_mode == "ansi":
            chars = np.array([".", "@", "A", "G"])
            return "\n".join("".join(row) for row in chars[self._obs()]) + "\n"
        if self.render_mode == "rgb_array":
            return render_rgb(self._obs())
        return None


class OneHotPlanes(gym.ObservationWrapper):
    """The label matrix as the network sees it: one 0/1 plane per non-empty code (obstacle, agent,
    goal, in `CHANNEL_CODES` order), flattened to a uint8 vector of 3·L·W.

    For libraries that take only images or flat vectors, e.g. Stable-Baselines3, whose
    ``check_env`` accepts ``OneHotPlanes(gymnasium.make("clars/GridPath-v0", map=...))`` without
    warnings. A flat vector rather than a (3, L, W) image: SB3 warns for images smaller than 36×36
    cells, and would divide an image by 255. ``planes.reshape(3, L, W)`` gives the planes back.
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.codes = np.array(CHANNEL_CODES, np.int8)[:, None, None]
        self.observation_space = gym.spaces.Box(0, 1, (self.codes.size * env.observation_space.shape[0]
                                                       * env.observation_space.shape[1],), np.uint8)

    def observation(self, labels: np.ndarray) -> np.ndarray:
        return (labels[None] == self.codes).astype(np.uint8).ravel()


PALETTE = np.array([[245, 245, 245], [60, 60, 70], [30, 110, 230], [40, 170, 70]], dtype=np.uint8)


def render_rgb(labels: np.ndarray, cell: int = 16) -> np.ndarray:
    """An RGB image of a label matrix: one ``cell``×``cell`` block per grid cell."""
    image = PALETTE[labels]
    return np.repeat(np.repeat(image, cell, axis=0), cell, axis=1)


@dataclass
class VecStep:
    """One step of every copy, before auto-reset: ``next_agent`` is the final cell of an episode
    that just ended, so the last transition of each episode is kept."""

    agent: np.ndarray  # (n, 2) int16, cell before the move
    goal: np.ndarray  # (n, 2) int16
    next_agent: np.ndarray  # (n, 2) int16, cell after the move
    reward: np.ndarray  # (n,) float32 extrinsic reward
    terminated: np.ndarray  # (n,) bool
    truncated: np.ndarray  # (n,) bool
    success: np.ndarray  # (n,) bool


class VecGridPath:
    """``n`` independent copies of one map, stepped together with array operations.

    Copies whose episode ended are reset to a new random task (drawn from ``rng``) after the step,
    unless ``auto_reset=False`` (evaluation on fixed tasks, where a finished copy just waits).
    """

    def __init__(self, blocked, n, rng, rewards: Rewards = Rewards(), max_steps=None, auto_reset=True):
        self.blocked = np.asarray(blocked, dtype=bool)
        self.n = int(n)
        self.rng = rng
        self.rewards = rewards
        self.max_steps = int(max_steps or 5 * max(self.blocked.shape))
        self.auto_reset = auto_reset
        self.sampler = TaskSampler(self.blocked)
        self.agent = np.zeros((self.n, 2), np.int16)
        self.goal = np.zeros((self.n, 2), np.int16)
        self.steps = np.zeros(self.n, np.int64)
        self.active = np.ones(self.n, bool)

    def reset(self, mask=None):
        """Draw new tasks for the copies in ``mask`` (all copies when None)."""
        index = np.arange(self.n) if mask is None else np.flatnonzero(mask)
        if len(index):
            self.agent[index], self.goal[index] = self.sampler.sample(self.rng, len(index))
            self.steps[index] = 0
            self.active[index] = True

    def set_tasks(self, starts, goals):
        """Fix the tasks of all copies (rows of ``starts`` and ``goals``)."""
        self.agent[:] = starts
        self.goal[:] = goals
        self.steps[:] = 0
        self.active[:] = True

    def step(self, actions) -> VecStep:
        actions = np.asarray(actions)
        if actions.shape != (self.n,) or actions.dtype.kind not in "iu" or actions.min() < 0 or actions.max() > 3:
            raise ValueError(f"actions must be {self.n} integers in 0..3, got {actions!r}")
        next_agent, reward, terminated, success, _ = _transition(
            self.blocked, self.agent, self.goal, actions, self.rewards
        )
        self.steps += 1
        truncated = ~terminated & (self.steps >= self.max_steps)
        result = VecStep(self.agent.copy(), self.goal.copy(), next_agent, reward, terminated, truncated, success)
        self.agent = next_agent.copy()
        done = terminated | truncated
        if self.auto_reset:
            self.reset(done)
        else:
            self.active &= ~done
        return result

    def state_dict(self):
        return {"agent": self.agent.copy(), "goal": self.goal.copy(), "steps": self.steps.copy(),
                "active": self.active.copy()}

    def load_state_dict(self, state):
        for key in ("agent", "goal", "steps", "active"):
            getattr(self, key)[:] = state[key]


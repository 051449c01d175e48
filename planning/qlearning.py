"""Tabular Q-learning baseline (Watkins 1992; the paper's reference [12]).

States are cells, actions the 8 moves. Reward: minus the move's cost
(cells), ``block_reward`` for a move into an obstacle or off the map (the
agent stays where it is), plus ``goal_reward`` on reaching the goal, which
ends the episode, and a potential-based shaping term towards the goal
(``shaping``; 0 switches it off). Actions are epsilon-greedy, epsilon decaying per episode
from ``epsilon`` to ``epsilon_min``. One iteration is one episode (numba,
capped at ``max_steps`` moves), after which the greedy path is read off the
Q-table; it may fail (a loop or a dead end), and then the iteration has no
path. The Q-table is kept across changes of the grid: it is the learnt state.
"""

from __future__ import annotations

import numpy as np

from planning import _qlearning_kernels as K
from planning._params import Param
from planning.api import Planner
from planning.grid import Grid


#: Largest reward magnitude (cells) and episode length accepted.
MAX_REWARD = 1e6
MAX_STEPS = 10_000_000


class QLearningPlanner(Planner):
    """Epsilon-greedy tabular Q-learning; one iteration is one episode.

    Parameters
    ----------
    seed : int or numpy.random.Generator
    alpha : float, default 0.5
        Learning rate, in (0, 1].
    gamma : float, default 0.99
        Discount factor, in [0, 1].
    epsilon, epsilon_min, epsilon_decay : float, default 0.3, 0.05, 0.97
        Exploration rate of the first episode, its floor, and its factor per
        episode: 0 <= epsilon_min <= epsilon <= 1 and 0 < epsilon_decay <= 1.
    block_reward : float, default -5.0
        Reward of a blocked move (cells), in [-1e6, 1e6].
    goal_reward : float, default 100.0
        Reward on reaching the goal (cells), in [-1e6, 1e6].
    shaping : float, default 1.0
        In [0, 1e6].
        Weight of potential-based reward shaping towards the goal (minus the
        octile distance as potential); it keeps the optimal policy and plays
        the role of ACO's distance heuristic. 0 gives plain Q-learning, which
        rarely has a greedy path after 80 episodes at 20 x 20.
    max_steps : int or None
        Move cap per episode, in [1, 10**7]; default ``min(40000, 4 * rows * cols)``.

    Every parameter is checked for type, finiteness and range (a ValueError names it).
    """

    name = "qlearning"
    aliases = ("q-learning",)
    label = "Q-learning"
    colour = "tab:purple"
    work_unit = "episode step"
    work_seconds = 4.2e-8
    parameters = (
        Param("alpha", "real", 0.5, 0.0, 1.0, lo_open=True, doc="learning rate"),
        Param("gamma", "real", 0.99, 0.0, 1.0, doc="discount factor"),
        Param("epsilon", "real", 0.3, 0.0, 1.0, doc="exploration rate of the first episode"),
        Param("epsilon_min", "real", 0.05, 0.0, 1.0, doc="floor of the exploration rate, at most epsilon"),
        Param("epsilon_decay", "real", 0.97, 0.0, 1.0, lo_open=True, doc="exploration factor per episode"),
        Param("block_reward", "real", -5.0, -MAX_REWARD, MAX_REWARD, doc="reward (cells) of a blocked move"),
        Param("goal_reward", "real", 100.0, -MAX_REWARD, MAX_REWARD, doc="reward (cells) on reaching the goal"),
        Param("shaping", "real", 1.0, 0.0, MAX_REWARD, doc="weight of potential-based shaping; 0: plain Q-learning"),
        Param("max_steps", "int", None, 1, MAX_STEPS, optional=True,
              doc="move cap per episode; none: min(40000, 4 x rows x cols)"),
    )

    def __init__(self, seed: int | np.random.Generator | None = 0, **params):
        super().__init__(seed, **params)
        own, p = self.name, self.params
        self.alpha, self.gamma = p["alpha"], p["gamma"]
        self.epsilon0, self.epsilon_min, self.epsilon_decay = p["epsilon"], p["epsilon_min"], p["epsilon_decay"]
        if self.epsilon_min > self.epsilon0:
            raise ValueError(f"{own}: epsilon_min must not exceed epsilon, got epsilon_min = {self.epsilon_min!r} "
                             f"and epsilon = {self.epsilon0!r}")
        self.block_reward, self.goal_reward, self.shaping = p["block_reward"], p["goal_reward"], p["shaping"]
        self.max_steps_param = p["max_steps"]
        self.q: np.ndarray | None = None
        self.episodes = 0
        #: Moves of the last episode and whether it reached the goal.
        self.last_steps, self.last_reached = 0, False

    def _reset(self) -> None:
        rows, cols = self.grid.shape
        # Zero start values are optimistic against negative step rewards,
        # which drives systematic exploration of untried moves.
        self.q = np.zeros((rows * cols, 8))
        self.episodes = 0
        self.max_steps = self.max_steps_param or int(min(40000, 4 * rows * cols))

    def _changed(self, old_grid: Grid) -> None:
        # Keep the Q-table (learnt state); exploration is not restarted either.
        pass

    def _iterate(self) -> np.ndarray | None:
        cols = self.grid.cols
        s = self.start[0] * cols + self.start[1]
        g = self.goal[0] * cols + self.goal[1]
        if s == g:
            return np.array([self.start], dtype=np.int64)
        eps = max(self.epsilon_min, self.epsilon0 * self.epsilon_decay**self.episodes)
        seed = int(self.rng.integers(0, 2**31 - 1))
        self.last_steps, self.last_reached = K.episode(
            self.grid.allowed, self.q, s, g, self.alpha, self.gamma, eps,
            self.block_reward, self.goal_reward, self.shaping, self.max_steps, seed,
        )
        self.episodes += 1
        path = K.greedy_path(self.grid.allowed, self.q, s, g)
        return path if len(path) else None

    def _work(self) -> float:
        return float(max(self.last_steps, 1)) if self.start != self.goal else 1.0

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
from planning._params import check_int, check_real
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

    def __init__(
        self,
        seed: int | np.random.Generator | None = 0,
        alpha: float = 0.5,
        gamma: float = 0.99,
        epsilon: float = 0.3,
        epsilon_min: float = 0.05,
        epsilon_decay: float = 0.97,
        block_reward: float = -5.0,
        goal_reward: float = 100.0,
        shaping: float = 1.0,
        max_steps: int | None = None,
    ):
        super().__init__(seed)
        own = self.name
        self.alpha = check_real("alpha", alpha, 0.0, 1.0, lo_open=True, owner=own)
        self.gamma = check_real("gamma", gamma, 0.0, 1.0, owner=own)
        self.epsilon0 = check_real("epsilon", epsilon, 0.0, 1.0, owner=own)
        self.epsilon_min = check_real("epsilon_min", epsilon_min, 0.0, 1.0, owner=own)
        if self.epsilon_min > self.epsilon0:
            raise ValueError(f"{own}: epsilon_min must not exceed epsilon, got epsilon_min = {epsilon_min!r} "
                             f"and epsilon = {epsilon!r}")
        self.epsilon_decay = check_real("epsilon_decay", epsilon_decay, 0.0, 1.0, lo_open=True, owner=own)
        self.block_reward = check_real("block_reward", block_reward, -MAX_REWARD, MAX_REWARD, owner=own)
        self.goal_reward = check_real("goal_reward", goal_reward, -MAX_REWARD, MAX_REWARD, owner=own)
        self.shaping = check_real("shaping", shaping, 0.0, MAX_REWARD, owner=own)
        self.max_steps_param = None if max_steps is None else check_int("max_steps", max_steps, 1, MAX_STEPS,
                                                                        owner=own)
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

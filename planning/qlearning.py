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
from planning.api import Planner
from planning.grid import Grid


class QLearningPlanner(Planner):
    """Epsilon-greedy tabular Q-learning; one iteration is one episode.

    Parameters
    ----------
    seed : int or numpy.random.Generator
    alpha : float, default 0.5
        Learning rate.
    gamma : float, default 0.99
        Discount factor.
    epsilon, epsilon_min, epsilon_decay : float, default 0.3, 0.05, 0.97
        Exploration rate of the first episode, its floor, and its factor per episode.
    block_reward : float, default -5.0
        Reward of a blocked move (cells).
    goal_reward : float, default 100.0
        Reward on reaching the goal (cells).
    shaping : float, default 1.0
        Weight of potential-based reward shaping towards the goal (minus the
        octile distance as potential); it keeps the optimal policy and plays
        the role of ACO's distance heuristic. 0 gives plain Q-learning, which
        rarely has a greedy path after 80 episodes at 20 x 20.
    max_steps : int or None
        Move cap per episode; default ``min(40000, 4 * rows * cols)``.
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
        if not 0.0 < alpha <= 1.0:
            raise ValueError(f"alpha must be in (0, 1], got {alpha}")
        if not 0.0 <= gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {gamma}")
        if not (0.0 <= epsilon_min <= epsilon <= 1.0 and 0.0 < epsilon_decay <= 1.0):
            raise ValueError(
                "need 0 <= epsilon_min <= epsilon <= 1 and 0 < epsilon_decay <= 1, got "
                f"{epsilon_min}, {epsilon}, {epsilon_decay}"
            )
        if max_steps is not None and max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {max_steps}")
        self.alpha, self.gamma = float(alpha), float(gamma)
        self.epsilon0, self.epsilon_min, self.epsilon_decay = float(epsilon), float(epsilon_min), float(epsilon_decay)
        self.block_reward, self.goal_reward = float(block_reward), float(goal_reward)
        self.shaping = float(shaping)
        self.max_steps_param = max_steps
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

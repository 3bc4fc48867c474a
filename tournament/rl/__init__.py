"""Learning agents: the game as PettingZoo and Gymnasium environments (``pip install
-e '.[rl]'``), and any policy as a strategy (``policy``, numpy only)."""

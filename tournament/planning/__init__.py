"""Planning: the LP of the thesis, its solvers, the enemy's predicted occupancy, lag."""

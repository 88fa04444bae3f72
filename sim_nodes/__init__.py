"""PyBullet plants: the only place pybullet is imported."""

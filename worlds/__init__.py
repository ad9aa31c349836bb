"""worlds: the simulated POLAR robot, its objects, placing areas and rooms."""

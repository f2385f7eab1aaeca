"""The GlobalPlanner for n links against OMPL RRT-Connect: :mod:`sim.bench.global_n.measure`."""

"""sim: the pymunk world, the Rerun recorder and the programs a user runs."""

# The healthy robot: no injected fault (the fault group's own defaults).

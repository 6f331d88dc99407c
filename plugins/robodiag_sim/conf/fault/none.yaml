# healthy robot
faults: []

# A stricter drift alarm (drift=strict); every other key keeps DriftSettings' default.
threshold: 3.0

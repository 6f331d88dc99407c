name: toy_cycle
stages:
  acquire: toy.loop_a
  detect: toy.loop_b

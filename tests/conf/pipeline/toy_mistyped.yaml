name: toy_mistyped
stages:
  acquire: toy.make
  detect: toy.wants_recording

"""robodiag-plugin-template: a third-party robodiag plugin, packaged on its own."""

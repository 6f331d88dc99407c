"""Entry-point module: importing it registers the sim plugin's stages and components."""

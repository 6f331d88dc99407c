"""Entry-point module: importing it registers the health plugin's stages and components."""

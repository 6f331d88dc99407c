"""Entry-point module: importing it registers the fpde plugin's stages and components."""

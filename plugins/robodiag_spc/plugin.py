"""Entry-point module: importing it registers the spc plugin's stages and components."""

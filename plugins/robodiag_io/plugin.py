"""Entry-point module: importing it registers the io plugin's stages and components."""

"""Input and output: validated TOML files, atomic writes, design files and their exports."""

"""The scenarios shipped with the package (TOML files read by `load_scenario`)."""

__all__: list[str] = []

"""policy: TARI, the Whittle index, baselines and simulations; built in a later issue."""

__all__: list[str] = []

"""forecast: next-state forecasters (ARX, gradient boosting, kNN) and rollout; built in a later issue."""

__all__: list[str] = []

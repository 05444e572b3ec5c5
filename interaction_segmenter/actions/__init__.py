"""Action segmentation (method 2): the Competitive Layer Model. Filled by issue 9."""

__all__: list[str] = []

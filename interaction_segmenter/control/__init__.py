"""Controller selection and stiffness (method 3): the variance criterion. Filled by issue 10."""

__all__: list[str] = []

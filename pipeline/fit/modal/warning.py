"""The warning the modal basis raises (its options are ``pipeline.options.ModalBasisOptions``)."""


class ModalBasisWarning(UserWarning):
    """Something about the modal data worth a look (label disagreements, fallbacks)."""

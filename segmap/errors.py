"""The one exception segmap raises for bad input or bad parameters."""


class SegmapError(Exception):
    """A problem with the user's input, reported as one line.

    Parameters
    ----------
    message : str
        What is wrong, phrased for the user.
    path : str or os.PathLike, optional
        The file the problem is in; it is put in front of the message.
    """

    def __init__(self, message, path=None):
        self.message = str(message)
        self.path = None if path is None else str(path)
        super().__init__(self.__str__())

    def __str__(self):
        return f"{self.path}: {self.message}" if self.path else self.message

"""The one error type users see: `where` (a file, file:line or a field) and `what`."""


class LocomotionError(Exception):
    def __init__(self, where, what):
        self.where, self.what = str(where), str(what)
        super().__init__(f"{self.where}: {self.what}")

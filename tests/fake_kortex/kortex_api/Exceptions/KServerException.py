"""Fake of kortex_api.Exceptions.KServerException: what a Kortex call raises when the arm answers
with an error (get_error_code / get_error_sub_code, as Kinova's error-management example reads them)."""

from kortex_api.autogen.messages import Errors_pb2


class KServerException(Exception):
    def __init__(self, error_code: int, sub_code: int, description: str = ""):
        super().__init__(error_code, sub_code, description)
        self._error_code, self._sub_code, self._description = error_code, sub_code, description

    def get_error_code(self) -> int:
        return self._error_code

    def get_error_sub_code(self) -> int:
        return self._sub_code

    def __str__(self) -> str:
        return (f"Server error name={Errors_pb2.ERROR_NAMES.get(self._error_code, self._error_code)}, "
                f"sub name={Errors_pb2.SUB_ERROR_NAMES.get(self._sub_code, self._sub_code)} => {self._description}")

"""
Process entry of the herald_sim nodes: rclpy start-up, clean stop on a signal, exit codes.

rclpy's own signal handler shuts the context down at once; the nodes instead finish
their work on SIGINT or SIGTERM (the recorder closes its bag, the simulator logs its
message counts), so they install ``StopRequest`` and poll it.
"""

import copy
import signal
import sys
from typing import Any, Callable, Dict, List, Optional, Tuple

from herald_sim.config import ConfigError
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_BAD_CONFIGURATION = 2
STRING, STRINGS = ParameterType.PARAMETER_STRING, ParameterType.PARAMETER_STRING_ARRAY
DOUBLE, BOOL = ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_BOOL


class NodeError(RuntimeError):
    """A node cannot do its job; the message says why (printed, exit code 1)."""


class StopRequest:
    """Becomes true when the process receives SIGINT or SIGTERM."""

    def __init__(self) -> None:
        self.signal_name = ''
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, self._handle)

    def _handle(self, signum: int, _frame) -> None:
        self.signal_name = signal.Signals(signum).name

    def __bool__(self) -> bool:
        return bool(self.signal_name)


def read_once(type_: int, description: str, **constraints) -> ParameterDescriptor:
    """Return the descriptor of a parameter read once at start-up (read-only)."""
    return ParameterDescriptor(type=type_, description=description, read_only=True,
                               **constraints)


def declare_parameters(node: Node, table: Dict[str, Tuple[Any, ParameterDescriptor]]) -> dict:
    """
    Declare ``{name: (default, descriptor)}`` and return the values (overrides applied).

    rclpy 7 infers the type of an empty list default as a byte array, so a string array
    is declared by its type, set to its default when no override was given, and only then
    made read-only if its descriptor says so.
    """
    values = {}
    for name, (default, descriptor) in table.items():
        if descriptor.type != ParameterType.PARAMETER_STRING_ARRAY:
            values[name] = node.declare_parameter(name, default, descriptor).value
            continue
        writable = copy.copy(descriptor)
        writable.read_only = False
        declared = node.declare_parameter(name, Parameter.Type.STRING_ARRAY, writable)
        if declared.type_ == Parameter.Type.NOT_SET:
            node.set_parameters([Parameter(name, Parameter.Type.STRING_ARRAY, list(default))])
        if descriptor.read_only:
            node.set_descriptor(name, descriptor)
        values[name] = list(node.get_parameter(name).value)
    return values


def parameter_error(node: str, name: str, problem: str) -> ConfigError:
    """Return the error of a bad parameter of ``node``."""
    return ConfigError(f'{node} parameters', name, problem)


def rejected(reason: str) -> SetParametersResult:
    """Return the result of a rejected parameter change."""
    return SetParametersResult(successful=False, reason=reason)


def run_node(program: str, body: Callable[[StopRequest], int],
             args: Optional[List[str]] = None) -> int:
    """
    Initialise rclpy without its signal handlers, run ``body`` and return its exit code.

    A ``ConfigError`` or rclpy ``ParameterException`` (bad parameters, no such
    scenario) exits with 2, a ``NodeError`` with 1; the reason is printed on stderr.
    Anything else is a programming error and keeps its traceback.
    """
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    try:
        return body(StopRequest())
    except (ConfigError, ParameterException) as error:
        print(f'{program}: error: {error}', file=sys.stderr)
        return EXIT_BAD_CONFIGURATION
    except NodeError as error:
        print(f'{program}: error: {error}', file=sys.stderr)
        return EXIT_FAILURE
    finally:
        rclpy.try_shutdown()

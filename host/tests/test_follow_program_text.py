"""The whole URScript text of the follow program, as the driver sends it, for every configuration it can make:
checked by a small structural checker of its own (not `sim.urscript`, the interpreter the simulator runs it
with), against the URScript manual: every line one statement, def/thread/if/while blocks closed by ``end``,
``elif``/``else`` only in an ``if``, ``return`` only in a function, ``break``/``continue`` only in a loop,
well-formed expressions, only the manual's functions (and the program's own) with their documented keyword
arguments, every name read assigned somewhere, and every RTDE register an integer literal in 24..47 (the
general-purpose registers 0..23 belong to fieldbuses and other clients)."""
import re

import pytest

from slipgrip.devices import rtde_protocol as rp
from slipgrip.devices import ur_script
from slipgrip.devices.ur_rtde import URConfig

#: the URScript manual's functions the program may call, with their parameter names (CB3 3.x / e-Series 5.x)
MANUAL_FUNCTIONS = {
    "norm": ("a",), "point_dist": ("p_from", "p_to"), "pose_trans": ("p_from", "p_from_to"),
    "pose_inv": ("p_from",), "interpolate_pose": ("p_from", "p_to", "alpha"),
    "get_inverse_kin": ("x", "qnear", "maxPositionError", "maxOrientationError", "tcp"),
    "get_actual_joint_positions": (), "get_actual_tcp_pose": (), "get_steptime": (),
    "servoj": ("q", "a", "v", "t", "lookahead_time", "gain"), "stopl": ("a", "aRot"),
    "sleep": ("t",), "sync": (), "textmsg": ("s1", "s2"),
    "read_input_float_register": ("address",), "read_input_integer_register": ("address",),
    "write_output_integer_register": ("address", "value"),
}
REGISTER_FUNCTION = re.compile(r"(read|write)_(input|output)_(float|integer|boolean)_register")
FIRST_REGISTER, LAST_REGISTER = 24, 47

_TOKEN = re.compile(r"""\s*(?:(?P<num>\d+\.\d*(?:[eE][+-]?\d+)?|\d+(?:[eE][+-]?\d+)?|\.\d+)|(?P<str>"[^"]*"|'[^']*')
                    |(?P<name>[A-Za-z_]\w*)|(?P<op>==|!=|<=|>=|[-+*/%<>=()\[\],:]))""", re.X)
_BINARY = {"or", "and", "==", "!=", "<", "<=", ">", ">=", "+", "-", "*", "/", "%"}
_KEYWORDS = {"def", "thread", "end", "if", "elif", "else", "while", "return", "local", "global", "and", "or",
             "not", "True", "False", "break", "continue", "halt", "run", "join", "kill", "sec"}


class ScriptError(AssertionError):
    pass


def _without_comment(raw: str) -> str:
    quote = None
    for i, ch in enumerate(raw):
        if ch in "\"'" and quote in (None, ch):
            quote = None if quote else ch
        elif ch == "#" and quote is None:
            return raw[:i]
    return raw


def logical_lines(text: str) -> list[tuple[int, list[tuple[str, str]]]]:
    """(line number, tokens) per logical line: comments dropped, a line continues while a bracket is open."""
    out, current, depth, start = [], [], 0, 1
    for number, raw in enumerate(text.split("\n"), 1):
        line = _without_comment(raw)
        pos = 0
        if not current:
            start = number
        while pos < len(line):
            if not line[pos:].strip():
                break
            m = _TOKEN.match(line, pos)
            if m is None:
                raise ScriptError(f"line {number}: cannot read {line[pos:].strip()!r}")
            kind = m.lastgroup
            current.append((kind, m.group(kind)))
            depth += m.group(kind) in "([" if kind == "op" else 0
            depth -= m.group(kind) in ")]" if kind == "op" else 0
            if depth < 0:
                raise ScriptError(f"line {number}: unbalanced bracket")
            pos = m.end()
        if depth == 0 and current:
            out.append((start, current))
            current = []
    if depth or current:
        raise ScriptError("a bracket is never closed")
    return out


class _Expression:
    """A validating recursive descent over one expression's tokens; records calls and names read."""

    def __init__(self, toks, line, calls, reads) -> None:
        self.t, self.i, self.line, self.calls, self.reads = toks, 0, line, calls, reads

    def peek(self, text=None):
        if self.i >= len(self.t):
            return None
        return self.t[self.i] if text is None else (self.t[self.i][1] == text)

    def take(self, text=None):
        tok = self.peek()
        if tok is None or (text is not None and tok[1] != text):
            raise ScriptError(f"line {self.line}: expected {text or 'more'}, got {tok[1] if tok else 'end'}")
        self.i += 1
        return tok

    def expression(self) -> None:
        self.unary()
        while self.peek() is not None and self.peek()[1] in _BINARY:
            self.take()
            self.unary()

    def unary(self) -> None:
        if self.peek("-") or self.peek("not"):
            self.take()
        self.postfix()

    def postfix(self) -> None:
        kind, text = self.take()
        if kind == "num" or kind == "str" or text in ("True", "False"):
            pass
        elif text == "(":
            self.expression()
            self.take(")")
        elif text == "[":
            self.items("]")
        elif kind == "name" and text == "p" and self.peek("["):
            self.take("[")
            if self.items("]") != 6:
                raise ScriptError(f"line {self.line}: a pose literal p[…] has six numbers")
        elif kind == "name" and text not in _KEYWORDS:
            if self.peek("("):
                self.take("(")
                self.call(text)
            else:
                self.reads.add(text)
        else:
            raise ScriptError(f"line {self.line}: unexpected {text!r} in an expression")
        while self.peek("["):
            self.take("[")
            self.expression()
            self.take("]")

    def items(self, close: str) -> int:
        n = 0
        while not self.peek(close):
            self.expression()
            n += 1
            if not self.peek(close):
                self.take(",")
        self.take(close)
        return n

    def call(self, name: str) -> None:
        positional, keywords = [], []
        while not self.peek(")"):
            if self.i + 1 < len(self.t) and self.t[self.i][0] == "name" and self.t[self.i + 1][1] == "=":
                keywords.append(self.take()[1])
                self.take("=")
                self.expression()
            else:
                if keywords:
                    raise ScriptError(f"line {self.line}: a positional argument after a keyword one in {name}")
                start = self.i
                self.expression()
                positional.append(self.t[start:self.i])
            if not self.peek(")"):
                self.take(",")
        self.take(")")
        self.calls.append((self.line, name, positional, keywords))

    def done(self) -> None:
        if self.peek() is not None:
            raise ScriptError(f"line {self.line}: unexpected {self.peek()[1]!r}")


def check_program(text: str) -> dict:
    """Checks one ``def … end`` program; returns what it found: defined functions, assigned names, calls and
    the registers each register function used, {function: set of indices}."""
    lines = logical_lines(text)
    stack: list[str] = []      # open blocks: def, thread, if, else, while
    calls: list = []
    reads: set[str] = set()
    assigned: set[str] = set()
    functions: dict[str, int] = {}
    for number, toks in lines:
        head = toks[0][1]
        ex = _Expression(toks, number, calls, reads)
        if not stack and head != "def":
            raise ScriptError(f"line {number}: everything must be inside the program's def")
        if head in ("def", "thread"):
            ex.take()
            name = ex.take()[1]
            ex.take("(")
            params = []
            while not ex.peek(")"):
                params.append(ex.take()[1])
                if not ex.peek(")"):
                    ex.take(",")
            ex.take(")")
            ex.take(":")
            ex.done()
            if head == "thread" and params:
                raise ScriptError(f"line {number}: a thread takes no parameters")
            functions[name] = len(params)
            assigned.update(params)
            stack.append(head)
        elif head in ("if", "while", "elif"):
            ex.take()
            ex.expression()
            ex.take(":")
            ex.done()
            if head == "elif" and (not stack or stack[-1] != "if"):
                raise ScriptError(f"line {number}: elif outside an if (or after its else)")
            if head != "elif":
                stack.append(head)
        elif head == "else":
            ex.take()
            ex.take(":")
            ex.done()
            if not stack or stack[-1] != "if":
                raise ScriptError(f"line {number}: else outside an if (or a second else)")
            stack[-1] = "else"
        elif head == "end":
            ex.take()
            ex.done()
            if not stack:
                raise ScriptError(f"line {number}: end without an open block")
            stack.pop()
        elif head == "return":
            ex.take()
            if ex.peek() is not None:
                ex.expression()
            ex.done()
            if "def" not in stack:
                raise ScriptError(f"line {number}: return outside a function")
        elif head in ("break", "continue"):
            ex.take()
            ex.done()
            if "while" not in stack:
                raise ScriptError(f"line {number}: {head} outside a loop")
        elif head == "halt":
            ex.take()
            ex.done()
        elif head in ("local", "global") or (toks[0][0] == "name" and len(toks) > 1 and toks[1][1] == "="):
            if head in ("local", "global"):
                ex.take()
            name = ex.take()
            if name[0] != "name" or name[1] in _KEYWORDS:
                raise ScriptError(f"line {number}: cannot assign to {name[1]!r}")
            ex.take("=")
            ex.expression()
            ex.done()
            assigned.add(name[1])
        elif head in _KEYWORDS:
            raise ScriptError(f"line {number}: {head!r} does not start a statement")
        else:  # a call, or an element assignment x[i] = e
            ex.expression()
            if ex.peek("="):
                ex.take("=")
                ex.expression()
            elif calls[-1:] == [] or calls[-1][0] != number or toks[-1][1] != ")":
                raise ScriptError(f"line {number}: an expression statement must be a call")
            ex.done()
        if not stack:
            break
    if stack:
        raise ScriptError(f"{', '.join(stack)} block(s) never closed with end")
    if number != lines[-1][0]:
        raise ScriptError(f"line {lines[-1][0]}: text after the program's end")
    unknown = reads - assigned - set(functions)
    if unknown:
        raise ScriptError(f"names read but never assigned: {sorted(unknown)}")
    registers: dict[str, set[int]] = {}
    for line, name, positional, keywords in calls:
        if name in functions:
            if keywords or len(positional) != functions[name]:
                raise ScriptError(f"line {line}: {name} takes {functions[name]} positional arguments")
            continue
        if name not in MANUAL_FUNCTIONS:
            raise ScriptError(f"line {line}: {name} is not a URScript function this check knows")
        params = MANUAL_FUNCTIONS[name]
        if len(positional) > len(params) or any(k not in params[len(positional):] for k in keywords):
            raise ScriptError(f"line {line}: {name}({', '.join(params)}) called with {len(positional)} "
                              f"positional and keywords {keywords}")
        if REGISTER_FUNCTION.fullmatch(name):
            arg = positional[0] if positional else None
            if arg is None or len(arg) != 1 or arg[0][0] != "num" or not arg[0][1].isdigit():
                raise ScriptError(f"line {line}: {name}'s address must be an integer literal")
            index = int(arg[0][1])
            if not FIRST_REGISTER <= index <= LAST_REGISTER:
                raise ScriptError(f"line {line}: {name}({index}) is outside {FIRST_REGISTER}..{LAST_REGISTER}")
            registers.setdefault(name, set()).add(index)
    return {"functions": functions, "assigned": assigned, "calls": calls, "registers": registers}


def _configurations():
    """Every follow program the driver makes: each generation's control step with every setpoint rate whose
    period is a whole number of steps (≤ the watchdog's half, 50 ms), and the servo parameters' extremes."""
    for generation, max_frequency in (("CB3", rp.CB3_MAX_FREQUENCY), ("e-Series", rp.E_SERIES_MAX_FREQUENCY)):
        steptime = 1.0 / max_frequency
        for n in range(1, 100):
            if n * steptime > 0.05 + 1e-12:
                break
            yield f"{generation}-{max_frequency / n:g}Hz", URConfig(host="ur", frequency=max_frequency / n).program(
                steptime=steptime)
        for extreme in (dict(lookahead_time=0.03, servo_gain=2000.0), dict(lookahead_time=0.2, servo_gain=100.0)):
            yield f"{generation}-{extreme}", URConfig(host="ur", frequency=max_frequency, **extreme).program(
                steptime=steptime)


CONFIGURATIONS = list(_configurations())


@pytest.mark.parametrize("program", [p for _, p in CONFIGURATIONS], ids=[i for i, _ in CONFIGURATIONS])
def test_the_whole_follow_program_is_well_formed_urscript(program):
    text = program.script()
    assert text.endswith("end\n")  # the secondary interface runs a program once its closing end has arrived
    found = check_program(text)
    # the registers: the setpoints, counter and cycle number in, status and cycle out, all of 24..47
    assert found["registers"] == {
        "read_input_float_register": set(range(ur_script.POSE_REGISTER, ur_script.POSE_REGISTER
                                               + 6 * ur_script.SETPOINTS)),
        "read_input_integer_register": {ur_script.WATCHDOG_REGISTER, ur_script.FIRST_CYCLE_REGISTER},
        "write_output_integer_register": {ur_script.STATUS_REGISTER, ur_script.CYCLE_REGISTER}}
    # servoj with the controller's step as t and the configured smoothing, by the manual's keywords
    servoj = [c for c in found["calls"] if c[1] == "servoj"]
    assert [c[3] for c in servoj] == [["t", "lookahead_time", "gain"]]
    assert f"SG_STEPTIME = {program.steptime!r}" in text and f"SG_SUBSTEPS = {program.substeps}" in text
    assert "servoj(q, t=SG_STEPTIME, " in text
    # past the newest answer's last setpoint it extrapolates for enough cycles to cover the host's specified
    # lateness (e-Series at 500 Hz: 4 × 2 ms ≥ 8 ms), never fewer than EXTRAPOLATED, then holds
    e = program.extrapolated
    assert e >= ur_script.EXTRAPOLATED and e * program.period >= ur_script.HOST_LATENESS - 1e-12
    assert e == ur_script.EXTRAPOLATED or (e - 1) * program.period < ur_script.HOST_LATENESS
    assert f"while k < n and k < {ur_script.SETPOINTS - 1 + e}:" in text
    # the program stops the arm on its way out
    assert [c[1] for c in found["calls"]][-2:] == ["stopl", "textmsg"]


@pytest.mark.parametrize("text, message", [
    ("def f():\n  if True:\n    x = 1\nend\n", "never closed"),
    ("def f():\n  x = 1\nend\nend\n", "text after the program's end"),
    ("def f():\n  else:\nend\n", "else outside an if"),
    ("def f():\n  while True:\n  end\n  elif True:\nend\n", "elif outside an if"),
    ("def f():\n  break\nend\n", "break outside a loop"),
    ("def f():\n  x = read_input_float_register(23)\nend\n", r"outside 24\.\.47"),
    ("def f():\n  write_output_integer_register(48, 1)\nend\n", r"outside 24\.\.47"),
    ("def f():\n  local n = 30\n  x = read_input_float_register(n)\nend\n", "integer literal"),
    ("def f():\n  servoj([0, 0, 0, 0, 0, 0], t=0.008, lookahead=0.1)\nend\n", "servoj"),
    ("def f():\n  x = get_steptim()\nend\n", "not a URScript function"),
    ("def f():\n  x = y + 1\nend\n", "never assigned"),
    ("def f():\n  x = (1 + \nend\n", "bracket|expected"),
    ("def f():\n  x = 1 +\nend\n", "expected"),
    ("def f():\n  x = p[1, 2, 3]\nend\n", "six numbers"),
    ("def f():\n  1 + 2\nend\n", "must be a call"),
])
def test_the_checker_finds_what_it_looks_for(text, message):
    with pytest.raises(ScriptError, match=message):
        check_program(text)

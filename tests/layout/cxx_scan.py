"""A small C++ reader for the layout test: the #include lines of a file, and its function bodies
with their lengths. Not a parser: comments, string and character literals are blanked, then
braces are matched; a body is a `{` after a `)` (and the qualifiers, initializer list or trailing
return type that may follow it) that does not belong to a control statement or a lambda."""
import re

CONTROL = re.compile(r"\b(if|for|while|switch|catch|return|sizeof|decltype|alignof|static_assert)\s*$")


def blank(text):
    """The text with comments and literals replaced by spaces (newlines kept)."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i)); i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", text[i:j])); i = j
        elif c == 'R' and text.startswith('R"', i):
            m = re.match(r'R"([^(\s]*)\(', text[i:])
            if m:
                end = text.find(")" + m.group(1) + '"', i)
                j = n if end < 0 else end + len(m.group(1)) + 2
                out.append(re.sub(r"[^\n]", " ", text[i:j])); i = j
            else:
                out.append(c); i += 1
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c and text[j] != "\n":
                j += 2 if text[j] == "\\" else 1
            j = min(j + 1, n)
            out.append(c + " " * (j - i - 2) + c if j - i >= 2 else c); i = j
        else:
            out.append(c); i += 1
    return "".join(out)


def includes(text):
    return re.findall(r'^\s*#\s*include\s*[<"]([^>"]+)[>"]', text, flags=re.M)


def functions(text):
    """(name, first line, number of lines) of every function body in the text."""
    src = blank(text)
    src = re.sub(r"^\s*#.*$", lambda m: " " * len(m.group(0)), src, flags=re.M)  # preprocessor
    found = []
    stack = []  # (kind, name, line) per open brace
    line = 1
    for i, c in enumerate(src):
        if c == "\n":
            line += 1
        elif c == "{":
            kind, name = classify(src, i)
            stack.append((kind, name, line))
        elif c == "}" and stack:
            kind, name, start = stack.pop()
            if kind == "function" and not any(k == "function" for k, _, _ in stack):
                found.append((name, start, line - start + 1))
    return found


def classify(src, i):
    """What the brace at i opens: 'function' (with its name) or 'other'."""
    head = src[max(0, i - 600):i]
    # A lambda's or an initializer's brace: `](...) {`, `= {`, `return {`, `({`.
    stripped = head.rstrip()
    if not stripped or stripped[-1] in "=,({[;:" and not stripped.endswith("::"):
        if not stripped.endswith(")") and not re.search(r"\)\s*(const|noexcept|override|final|mutable|->[^;{}]*)?\s*:?\s*$", stripped):
            return "other", ""
    # Skip back over qualifiers, a trailing return type and a constructor's initializer list to
    # the `)` of the parameter list.
    m = re.search(r"\)\s*((const|noexcept(\([^()]*\))?|override|final|mutable|volatile|&|&&)\s*)*(->[^;{}()]*)?\s*$", stripped)
    if not m:
        m2 = re.search(r"\)\s*:\s*[^;{}]*$", stripped)  # an initializer list (members with ())
        if not m2:
            return "other", ""
    close = stripped.rfind(")", 0, (m.start() if m else len(stripped)) + 1)
    if m is None:
        # constructor with an initializer list: the `)` before the `:` that starts it
        colon = re.search(r"\)\s*:\s*[\w:<>]+[({]", stripped)
        if not colon:
            return "other", ""
        close = colon.start()
    depth, k = 0, close
    while k >= 0:
        if stripped[k] == ")":
            depth += 1
        elif stripped[k] == "(":
            depth -= 1
            if depth == 0:
                break
        k -= 1
    if k < 0:
        return "other", ""
    before = stripped[:k]
    if CONTROL.search(before) or before.rstrip().endswith("]") or re.search(r"\]\s*(<[^<>]*>)?\s*$", before):
        return "other", ""
    nm = re.search(r"([~\w:]+(<[^<>]*>)?|operator\s*[^\s(]+)\s*$", before)
    if not nm:
        return "other", ""
    name = nm.group(1)
    if name in ("if", "for", "while", "switch", "catch", "return") or name.endswith("::"):
        return "other", ""
    return "function", name

"""The YAML loader of scenes, grids and figure specs: a module of its own, so that a process that
only reads YAML (a figure, a table) does not import the engine and numba with ``lmcb.engine.scene``.

The loader is strict where PyYAML is lenient: a mapping that repeats a key is refused (PyYAML keeps
the last value silently), and a document whose aliases expand to more than ``MAX_NODES`` nodes
(a "billion laughs" under a valid key) or refer to themselves is refused before anything is built,
in time linear in the document's size: PyYAML shares an aliased node instead of copying it, but
whatever walks the result (the schema validation, a deep copy, a dump) pays for the expansion.
"""
import re

import yaml

#: Most nodes a document may expand to once its aliases are resolved (a scene has a few hundred;
#: an explicit ``particles`` list of 20,000 positions, the most ``rho: kernel_sum`` takes, 80,000).
MAX_NODES = 200_000


class SceneLoader(yaml.SafeLoader):
    """YAML 1.1's float rule needs a signed exponent (``1e+11``); scenes may write ``1e11``.
    Duplicate keys and alias bombs are refused (the module's docstring)."""

    def construct_document(self, node):
        _check_expansion(node)
        return super().construct_document(node)

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue  # `<<: *base` merges; explicit keys then override it, as YAML means
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:  # an unhashable key: the base constructor names the error
                    break
                if duplicate:
                    raise yaml.constructor.ConstructorError(
                        "while constructing a mapping", node.start_mark, f"found duplicate key {key!r}",
                        key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


def _check_expansion(root) -> None:
    """Refuse a node graph that expands (aliases copied out) to more than ``MAX_NODES`` nodes or
    holds a cycle; each distinct node is visited once (sizes memoised by identity)."""
    size = {}
    active = set()
    stack = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        if children_done:
            active.discard(key)
            children = _children(node)
            total = 1 + sum(size[id(c)] for c in children)
            size[key] = total
            if total > MAX_NODES:
                raise yaml.YAMLError(f"its aliases expand to more than {MAX_NODES} nodes (the one at line "
                                     f"{node.start_mark.line + 1}, lmcb.engine.yamlio.MAX_NODES); write the "
                                     "values out or use fewer aliases")
            continue
        if key in size:
            continue
        if key in active:
            raise yaml.YAMLError(f"an alias refers to a node that contains it (line {node.start_mark.line + 1}): "
                                 "recursive structures are not allowed")
        active.add(key)
        stack.append((node, True))
        for child in _children(node):
            if id(child) in active:
                raise yaml.YAMLError(f"an alias refers to a node that contains it (line {child.start_mark.line + 1}):"
                                     " recursive structures are not allowed")
            if id(child) not in size:
                stack.append((child, False))


def _children(node) -> list:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


SceneLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def describe_error(exc: yaml.YAMLError) -> str:
    """A YAML error on one line: what is wrong and where (PyYAML's own text spans several lines)."""
    if isinstance(exc, yaml.MarkedYAMLError):
        where = exc.problem_mark or exc.context_mark
        text = exc.problem or exc.context or "invalid YAML"
        if exc.context and exc.problem:
            text = f"{exc.context}: {exc.problem}"
        return f"{text} (line {where.line + 1}, column {where.column + 1})" if where else text
    return " ".join(str(exc).split())


def load_yaml(text: str):
    """Parse scene YAML (safe loader, with exponent floats such as 1e11 read as numbers; duplicate
    keys and alias bombs refused with ``yaml.YAMLError``)."""
    return yaml.load(text, Loader=SceneLoader)

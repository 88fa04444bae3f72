"""Message types of recorded topics: the Python class and the definition written to the bag.

A raw subscription or publisher still needs the message's Python class (rclpy checks it), and
rosbag2 stores each type's full definition (``ros2msg`` text with its dependencies) and its
``RIHS01`` type hash. Definitions come from rosbags' Jazzy typestore when its hash matches the
one the publishers announce; otherwise from the ``.msg`` files the installed packages ship
(``share/<pkg>/msg/*.msg``), so a newer or custom message is described as it really is.
"""

import importlib
from pathlib import Path

from robolab_ros.bag.errors import BagError

TYPE_HASH_UNKNOWN = ''


def split_type_name(msgtype):
    """Split ``'pkg/msg/Name'`` into ``('pkg', 'msg', 'Name')`` or raise :class:`BagError`."""
    parts = str(msgtype).split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts) or parts[1] != 'msg':
        raise BagError(f'message type {msgtype!r} is not of the form pkg/msg/Name')
    return tuple(parts)


def import_message_type(msgtype):
    """The Python class of ROS message type ``'pkg/msg/Name'``.

    Raises :class:`BagError` naming the type when its package is not installed in this Python
    environment (the one place an unavailable type is reported).
    """
    pkg, kind, name = split_type_name(msgtype)
    try:
        module = importlib.import_module(f'{pkg}.{kind}')
        cls = getattr(module, name)
        # the C type support (and the packages of nested types) load here, not at import
        type(cls).__import_type_support__()
    except (ImportError, AttributeError) as exc:
        raise BagError(f'message type {msgtype} is not available in this Python environment '
                       f'({type(exc).__name__}: {exc}); install its package') from None
    return cls


def _share_roots():
    """Directories that may hold ``<pkg>/msg/<Name>.msg`` (the ament index, then sys.prefix)."""
    import sys

    roots = []
    try:
        from ament_index_python.packages import get_packages_with_prefixes

        roots += sorted({Path(p) / 'share' for p in get_packages_with_prefixes().values()})
    except Exception:  # noqa: BLE001 - the index is optional
        pass
    roots.append(Path(sys.prefix) / 'share')
    return roots


class MessageCatalog:
    """Definitions (``ros2msg`` text + RIHS01 hash) of message types, for the bag writer.

    Parameters
    ----------
    share_roots : list of Path, optional
        Where installed ``.msg`` files are looked up; default: the ament index and
        ``sys.prefix/share``.
    prefer_installed : bool
        Read every definition from the installed ``.msg`` files even when the typestore knows
        the type (used to cross-check the two sources).
    """

    def __init__(self, share_roots=None, prefer_installed=False):
        from rosbags.typesys import Stores, get_typestore

        self.typestore = get_typestore(Stores.ROS2_JAZZY)
        self._installed = None
        self._share_roots = share_roots
        self.prefer_installed = prefer_installed

    def definition(self, msgtype, type_hash=TYPE_HASH_UNKNOWN):
        """``(msgdef, rihs01)`` of ``msgtype``; ``type_hash`` is what the publishers announce.

        The typestore's definition is used when it knows the type and its hash agrees with
        ``type_hash`` (or none is known); otherwise the installed ``.msg`` files. Raises
        :class:`BagError` when neither describes the type (or the hash still disagrees).
        """
        split_type_name(msgtype)
        store = self.typestore
        if not self.prefer_installed and msgtype in store.fielddefs:
            digest = store.hash_rihs01(msgtype)
            if not type_hash or digest == type_hash:
                return store.generate_msgdef(msgtype, ros_version=2)[0], digest
        store = self._installed_store()
        self._load_installed(store, msgtype, set())
        digest = store.hash_rihs01(msgtype)
        if type_hash and digest != type_hash:
            raise BagError(f'message type {msgtype}: the publishers announce type hash '
                           f'{type_hash}, the installed definition hashes to {digest}; '
                           'the recorder and the publishers use different versions of it')
        return store.generate_msgdef(msgtype, ros_version=2)[0], digest

    def _installed_store(self):
        if self._installed is None:
            from rosbags.typesys.store import Typestore

            self._installed = Typestore()
        return self._installed

    def _load_installed(self, store, msgtype, seen):
        """Register ``msgtype`` and every type it references from installed ``.msg`` files."""
        from rosbags.typesys import get_types_from_msg

        if msgtype in store.fielddefs or msgtype in seen:
            return
        seen.add(msgtype)
        pkg, kind, name = split_type_name(msgtype)
        roots = self._share_roots if self._share_roots is not None else _share_roots()
        path = next((r / pkg / kind / f'{name}.msg' for r in roots
                     if (r / pkg / kind / f'{name}.msg').is_file()), None)
        if path is None:
            raise BagError(f'message type {msgtype}: no definition found (not in the rosbags '
                           f'Jazzy typestore, no {pkg}/{kind}/{name}.msg installed)')
        types = get_types_from_msg(path.read_text(), msgtype)
        for _, fields in types.values():
            for ref in _referenced_types(fields):
                self._load_installed(store, ref, seen)
        store.register(types)


def _referenced_types(fields):
    """Names of the message types that rosbags field definitions refer to."""
    from rosbags.interfaces import Nodetype

    for _, (nodetype, sub) in fields:
        if nodetype == Nodetype.NAME:
            yield sub
        elif nodetype in (Nodetype.ARRAY, Nodetype.SEQUENCE) and sub[0][0] == Nodetype.NAME:
            yield sub[0][1]

"""Identification of the real arm from its own logs: armature, friction and a payload
(:mod:`pidga.ident.fit`), the excitation that makes a log identify them
(:mod:`pidga.ident.excite`), and the identified robot as a folder pidga loads
(:mod:`pidga.ident.store`)."""

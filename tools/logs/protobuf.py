"""Protobuf messages of an MCAP file read back from the schemas the file carries (a protobuf
schema record holds a `FileDescriptorSet`, as the MCAP spec says), with Google's protobuf
runtime: Foxglove's well-known messages (`/scene`, `/tf`, `/com`, `/log`) need nothing else to
be read, whatever version of foxglove-sdk wrote them."""

from __future__ import annotations

from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory


class Decoder:
    """Message classes built once per schema (by its id, name and data)."""

    def __init__(self):
        self._classes: dict[tuple, type] = {}

    def message_class(self, schema) -> type:
        key = (schema.id, schema.name, schema.data)
        cls = self._classes.get(key)
        if cls is None:
            if schema.encoding != "protobuf":
                raise ValueError(f"schema {schema.name!r}: encoding {schema.encoding!r}, "
                                 "not protobuf")
            files = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
            pool = descriptor_pool.DescriptorPool()
            for f in files.file:  # dependencies first, as a FileDescriptorSet lists them
                pool.Add(f)
            cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
            self._classes[key] = cls
        return cls

    def parse(self, schema, data: bytes):
        """The protobuf message itself (a ValueError if it does not parse)."""
        msg = self.message_class(schema)()
        try:
            msg.ParseFromString(data)
        except Exception as exc:  # google.protobuf.message.DecodeError
            raise ValueError(f"a {schema.name} message does not decode: {exc}") from exc
        return msg

    def decode(self, schema, encoding: str, data: bytes) -> dict:
        """A message of `encoding` as a dict of its fields (defaults included)."""
        if encoding != "protobuf" or schema is None:
            raise ValueError(f"cannot read a message encoded as {encoding!r}")
        return json_format.MessageToDict(self.parse(schema, data),
                                         preserving_proto_field_name=True,
                                         always_print_fields_with_no_presence=True)

#!/usr/bin/python3
"""Every service, method, message, field, enum and enum value of the API has a comment (a
client author's reference, docs/api.md): protoc's source info, leading or trailing comments.

Usage: comments_test.py --protoc PROTOC --proto-dir DIR FILE.proto...  (FILEs relative to DIR)
"""

import argparse
import os
import subprocess
import sys
import tempfile

from google.protobuf import descriptor_pb2

# descriptor.proto field numbers, the path elements of SourceCodeInfo.Location.path.
FILE_MESSAGE, FILE_ENUM, FILE_SERVICE = 4, 5, 6
MESSAGE_FIELD, MESSAGE_NESTED, MESSAGE_ENUM = 2, 3, 4
ENUM_VALUE, SERVICE_METHOD = 2, 2


def uncommented(f):
    """(kind, name) of every element of file descriptor `f` without a comment, and the count
    of elements looked at."""
    comments = {tuple(l.path) for l in f.source_code_info.location
                if l.leading_comments.strip() or l.trailing_comments.strip()}
    missing, seen = [], 0

    def look(path, kind, name):
        nonlocal seen
        seen += 1
        if tuple(path) not in comments:
            missing.append((kind, name))

    def enum(e, path, name):
        look(path, "enum", name)
        for i, v in enumerate(e.value):
            look(path + [ENUM_VALUE, i], "enum value", f"{name}.{v.name}")

    def message(m, path, name):
        look(path, "message", name)
        for i, field in enumerate(m.field):
            look(path + [MESSAGE_FIELD, i], "field", f"{name}.{field.name}")
        for i, nested in enumerate(m.nested_type):
            message(nested, path + [MESSAGE_NESTED, i], f"{name}.{nested.name}")
        for i, e in enumerate(m.enum_type):
            enum(e, path + [MESSAGE_ENUM, i], f"{name}.{e.name}")

    for i, m in enumerate(f.message_type):
        message(m, [FILE_MESSAGE, i], m.name)
    for i, e in enumerate(f.enum_type):
        enum(e, [FILE_ENUM, i], e.name)
    for i, s in enumerate(f.service):
        look([FILE_SERVICE, i], "service", s.name)
        for j, method in enumerate(s.method):
            look([FILE_SERVICE, i, SERVICE_METHOD, j], "rpc", f"{s.name}.{method.name}")
    return missing, seen


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--protoc", required=True)
    p.add_argument("--proto-dir", required=True)
    p.add_argument("protos", nargs="+")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "descriptors.pb")
        subprocess.run([args.protoc, "-I", args.proto_dir, "--include_source_info",
                        f"--descriptor_set_out={out}", *args.protos], check=True)
        files = descriptor_pb2.FileDescriptorSet()
        with open(out, "rb") as f:
            files.ParseFromString(f.read())
    total, failures = 0, 0
    for f in files.file:
        missing, seen = uncommented(f)
        total += seen
        for kind, name in missing:
            print(f"{f.name}: {kind} {name} has no comment")
            failures += 1
    # Counted, so that a parse that found nothing cannot pass.
    print(f"{total} elements in {len(files.file)} files, {failures} without a comment")
    return 0 if failures == 0 and total > 0 and len(files.file) == len(args.protos) else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Copies a build's binaries with their version string replaced by another of the same length.

Every service names its build in the messages it serves (served_by: "h2r-corrector@0.1.0+<commit>"),
so two builds' studies never compare equal under `h2r diff`. To show that a change leaves a study
unchanged, run it with the branch's binaries stamped as main's:

    bench/study/as_version.py build/bin /tmp/as-main 0.1.0+<branch commit> 0.1.0+<main commit>
    /tmp/as-main/h2r study ... --out B;  h2r diff A B
"""
import os
import sys


def main():
    if len(sys.argv) != 5 or sys.argv[1] in ('-h', '--help'):
        print(__doc__.strip())
        return 0 if len(sys.argv) == 2 else 2
    src, out, old, new = sys.argv[1:]
    if len(old) != len(new):
        print('as_version: the two version strings must have the same length', file=sys.stderr)
        return 2
    if not os.path.isdir(src):
        print(f'as_version: {src} is not a folder', file=sys.stderr)
        return 2
    os.makedirs(out, exist_ok=True)
    stamped = 0
    for name in sorted(os.listdir(src)):
        path = os.path.join(src, name)
        if not os.path.isfile(path):
            continue
        data = open(path, 'rb').read()
        n = data.count(old.encode())
        target = os.path.join(out, name)
        with open(target, 'wb') as f:
            f.write(data.replace(old.encode(), new.encode()))
        os.chmod(target, 0o755)
        stamped += n > 0
    print(f'{stamped} binaries stamped {new} in {out}')
    return 0 if stamped else 1


if __name__ == '__main__':
    sys.exit(main())

"""`vtol-tracking interfaces build|env|info`: the vendored message packages (px4_msgs, ...).

    vtol-tracking interfaces build [--force] [--workers N]  # build once into the cache
    eval "$(vtol-tracking interfaces env)"                   # export the paths a process needs
    vtol-tracking interfaces info [--json]                   # key, cache, package origins

Also runnable as ``python -m vtol_tracking.interfaces_cli ...`` (the Makefile does).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys

from . import interfaces

_ENV_VARS = ('PYTHONPATH', 'LD_LIBRARY_PATH', 'AMENT_PREFIX_PATH', 'CMAKE_PREFIX_PATH')


def cmd_build(args) -> int:
    try:
        install = interfaces.build(
            force=args.force, workers=args.workers, stream=None if args.quiet else sys.stderr
        )
    except interfaces.InterfacesError as exc:
        print(f'vtol-tracking interfaces build: {exc}', file=sys.stderr)
        return 2 if interfaces.missing_build_tools() else 1
    marker = interfaces.read_marker(install) or {}
    print(
        f'interfaces: {install} (key {marker.get("key")}, built in {marker.get("seconds")} s)',
        file=sys.stderr,
    )
    print(install)
    return 0


def cmd_env(args) -> int:
    env = interfaces.environment(base={})
    if env is None:
        print(
            'vtol-tracking interfaces env: not built; run `vtol-tracking interfaces build`',
            file=sys.stderr,
        )
        return 2
    for var in _ENV_VARS:
        # appended to what the shell has, as environment() does for a process
        print(f'export {var}="${{{var}:+${var}:}}"{shlex.quote(env[var])}')
    return 0


def cmd_info(args) -> int:
    data = interfaces.info()
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    print(f'source      : {data["source"]}')
    print(f'key         : {data["key"] or data["key_error"]}')
    print(f'cache       : {data["cache"]}')
    marker = data['marker'] or {}
    built = (
        f'{data["install"]} (built {marker.get("built_at")}, {marker.get("seconds")} s)'
        if data['install']
        else 'not built (vtol-tracking interfaces build)'
    )
    print(f'install     : {built}')
    for pkg, where in data['packages'].items():
        print(f'{pkg:<12}: {where or "missing"}')
    tools = data['missing_build_tools']
    print('build tools: ' + ('all found' if not tools else 'missing ' + '; '.join(tools)))
    return 0


def register(subparsers) -> None:
    """Add ``interfaces`` to the `vtol-tracking` command line (``func`` returns the exit code)."""
    p = subparsers.add_parser(
        'interfaces', help='build/locate px4_msgs, mavros_msgs, tf2_msgs without a ROS install'
    )
    sub = p.add_subparsers(dest='interfaces_command', metavar='ACTION')
    sub.required = True
    b = sub.add_parser('build', help='colcon-build the vendored packages once into the cache')
    b.add_argument('--force', action='store_true', help='rebuild even if the cache is valid')
    b.add_argument(
        '--workers',
        type=int,
        default=interfaces.WORKERS,
        help='colcon parallel workers (default: %(default)s)',
    )
    b.add_argument('--quiet', action='store_true', help="do not echo colcon's progress")
    b.set_defaults(func=cmd_build)
    e = sub.add_parser('env', help='print shell export lines for a process that imports them')
    e.set_defaults(func=cmd_env)
    i = sub.add_parser('info', help='cache key and location, where each package comes from')
    i.add_argument('--json', action='store_true')
    i.set_defaults(func=cmd_info)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='vtol-tracking')
    sub = ap.add_subparsers(dest='command')
    register(sub)
    args = ap.parse_args(['interfaces'] + list(sys.argv[1:] if argv is None else argv))
    return int(args.func(args) or 0)


if __name__ == '__main__':
    sys.exit(main())

"""Print the URDF of the cell (or of the bottle) generated from config/cell.yaml.

Used by the launch files as ``<param command=...>``; also handy on its own:
``./env.sh rosrun tams_pour cell_urdf > cell.urdf && check_urdf cell.urdf``.
"""
from __future__ import annotations

import argparse
import sys

from .. import cli
from ..cell.config import load_cell
from ..cell.tree import bottle_tree, cell_tree
from ..files import write_text_atomic
from ..geometry.urdf import urdf_from_tree


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(prog='cell_urdf', description=__doc__.splitlines()[0])
    parser.add_argument('--bottle', action='store_true', help='the bottle instead of the cell')
    parser.add_argument('--cell-config', type=cli.existing_file,
                        help='cell YAML (default: the package config)')
    parser.add_argument('--bottles-config', type=cli.existing_file, help='bottle table YAML')
    parser.add_argument('-o', '--output', type=cli.output_file,
                        help='write to this file instead of stdout')
    args = parser.parse_args(argv)
    try:
        cell = load_cell(args.cell_config, args.bottles_config)
    except ValueError as err:
        sys.exit(f'cell_urdf: {err}')
    tree = bottle_tree(cell.bottle, cell.bottle_mount.frame) if args.bottle else cell_tree(cell)
    text = urdf_from_tree(tree)
    if args.output:
        write_text_atomic(args.output, text)
    else:
        sys.stdout.write(text)

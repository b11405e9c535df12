#!/usr/bin/env python3
"""Rewrites run folders' config.yaml files written before paths became file-relative.

Until December 2026 a config's relative paths (data.root, model.vqvae_checkpoint,
model.init_checkpoint, data.unlabelled_roots) were relative to the working directory, which was
the repository root. Now they are relative to the file's own folder, and the shared folder is
${GRASP_SHARED_DIR}. Usage: scripts/migrate_run_configs.py REPO_ROOT FILE...  (run from anywhere;
the old paths are read as relative to REPO_ROOT). Files already migrated are left as they are.
"""
import os
import re
import sys

KEY = re.compile(r'^(  (?:root|vqvae_checkpoint|init_checkpoint): )(.*)$')
ITEM = re.compile(r'^(    - )(.*)$')


def migrate(value, repo, folder):
    v = value.strip().strip('"')
    if not v or v.startswith(('${', '../', '/')) and not v.startswith('../shared/'):
        return value
    if v.startswith('../shared/'):
        return '${GRASP_SHARED_DIR}/' + v[len('../shared/'):]
    return os.path.relpath(os.path.join(repo, v), folder)


def main():
    repo = os.path.abspath(sys.argv[1])
    for name in sys.argv[2:]:
        folder = os.path.dirname(os.path.abspath(name))
        lines, in_roots = [], False
        with open(name) as f:
            for line in f.read().split('\n'):
                m = KEY.match(line)
                if m:
                    line = m.group(1) + migrate(m.group(2), repo, folder)
                elif in_roots and ITEM.match(line):
                    m = ITEM.match(line)
                    line = m.group(1) + migrate(m.group(2), repo, folder)
                if line.startswith('  ') and not line.startswith('    '):
                    in_roots = line.startswith('  unlabelled_roots:')
                lines.append(line)
        text = '\n'.join(lines)
        with open(name + '.tmp', 'w') as f:
            f.write(text)
        os.replace(name + '.tmp', name)


if __name__ == '__main__':
    main()

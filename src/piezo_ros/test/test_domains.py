# Copyright 2026 The piezo_mpi authors
# SPDX-License-Identifier: Apache-2.0
"""Each test process takes a ROS domain of its own (piezo_ros.testing.free_domain_id)."""
import subprocess
import sys
import threading

from piezo_ros.testing import DOMAINS, free_domain_id

# flush: a pipe is block-buffered, and the child waits on its stdin with the id unsent otherwise.
_PICK = ("from piezo_ros.testing import free_domain_id; import sys; print(free_domain_id(), flush=True); "
         "sys.stdin.read()")


def test_processes_alive_at_once_get_different_domains_and_one_process_keeps_its_own():
    mine = free_domain_id()
    assert mine in DOMAINS and free_domain_id() == mine
    others = [subprocess.Popen([sys.executable, "-c", _PICK], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
              for _ in range(4)]
    # A child that never answers fails the test instead of hanging it: killed after 60 s, its
    # readline returns "".
    watchdog = threading.Timer(60.0, lambda: [p.kill() for p in others])
    watchdog.start()
    try:
        taken = [p.stdout.readline() for p in others]            # all four alive, each holding its domain
    finally:
        watchdog.cancel()
        for p in others:
            p.communicate("")
    assert all(t.strip().isdigit() for t in taken), taken
    taken = [int(t) for t in taken]
    assert len({mine, *taken}) == 5 and all(d in DOMAINS for d in taken)


def test_a_domain_a_dds_participant_uses_is_not_taken():
    """A participant binds 7410 + 250 d; a process that finds it bound passes the domain by."""
    import socket
    mine = free_domain_id()
    busy = [d for d in DOMAINS if d != mine][:len(DOMAINS) - 2]   # all but one other domain "in use"
    sockets = []
    try:
        for d in busy:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                s.bind(("127.0.0.1", 7410 + 250 * d))
            except OSError:
                s.close()                       # (really in use by some process here)
                continue
            sockets.append(s)
        left = set(DOMAINS) - {mine} - set(busy)
        child = subprocess.run([sys.executable, "-c", _PICK], input="", capture_output=True, text=True, timeout=60)
        assert int(child.stdout) in left, (child.stdout, child.stderr)
    finally:
        for s in sockets:
            s.close()

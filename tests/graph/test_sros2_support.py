"""What the README states about DDS security (SROS2): the Fast DDS of these wheels is built
without its security plugins, so an enclave cannot be used. If a future wheel ships them, this
test fails: then ship and test a keystore configuration (docs/security.md)."""

import subprocess
import sys

from rov_bringup import runs

PROBE = """
import rclpy
rclpy.init(args=['--ros-args', '--enclave', '/rov/probe'])
try:
    rclpy.create_node('probe')
    print('NODE CREATED')
except Exception as e:
    print('ERROR', e)
"""


def test_fast_dds_of_the_wheels_has_no_security_plugins(tmp_path):
    enclave = tmp_path / 'enclaves' / 'rov' / 'probe'
    enclave.mkdir(parents=True)
    for f in ('identity_ca.cert.pem', 'cert.pem', 'key.pem', 'permissions_ca.cert.pem',
              'governance.p7s', 'permissions.p7s'):  # fmt: skip
        (enclave / f).write_text('placeholder\n')
    with runs.DomainLock() as lock:
        env = runs.domain_env(
            lock.domain,
            ROS_SECURITY_ENABLE='true',
            ROS_SECURITY_STRATEGY='Enforce',
            ROS_SECURITY_KEYSTORE=str(tmp_path),
        )
        p = subprocess.run(
            [sys.executable, '-c', PROBE], capture_output=True, text=True, timeout=60, env=env
        )
    out = p.stdout + p.stderr
    assert 'Found security directory' in out, out  # rcl did look for the enclave
    assert "doesn't have the security libraries" in out, out
    assert 'NODE CREATED' not in out

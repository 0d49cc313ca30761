"""Domain reservation: ids in Linux's safe range, never shared by two live leases."""

from __future__ import annotations

from vtol_tracking.ros.domain import isolated_env, reserve_domain


def test_reserved_domains_are_in_the_safe_range_and_distinct():
    leases = [reserve_domain(seed=k) for k in range(12)]
    try:
        ids = [lease.domain_id for lease in leases]
        # ports 7400 + 250 id + ... stay below Linux's ephemeral range (32768..) for id <= 101
        assert all(1 <= i <= 101 for i in ids), ids
        assert len(set(ids)) == len(ids)
    finally:
        for lease in leases:
            lease.release()


def test_a_preferred_domain_that_is_taken_is_not_given_twice():
    with reserve_domain() as a:
        with reserve_domain(preferred=a.domain_id) as b:
            assert b.domain_id != a.domain_id
        with reserve_domain(preferred=a.domain_id) as c:  # freed b; a still holds its id
            assert c.domain_id != a.domain_id


def test_isolated_env_keeps_discovery_on_localhost():
    env = isolated_env(17, base={'ROS_LOCALHOST_ONLY': '1'}, dds_profile=False)
    assert env['ROS_DOMAIN_ID'] == '17'
    assert env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 'ROS_LOCALHOST_ONLY' not in env

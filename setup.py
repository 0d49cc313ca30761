"""vtol_tracking: ament_python package (colcon) that also installs with pip."""

from glob import glob

from setuptools import Extension, find_packages, setup

# The compiled form of core/_fastlaw.py (core/_claw.c). Optional: without a C compiler the
# install goes on and the Python form runs. No fused multiply-adds: the same doubles as Python.
_claw = Extension(
    'vtol_tracking.core._claw',
    ['vtol_tracking/core/_claw.c'],
    extra_compile_args=['-O2', '-ffp-contract=off', '-fno-fast-math'],
    optional=True,
)

package_name = 'vtol_tracking'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(include=[package_name, package_name + '.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
        # viewer layouts: rviz2 -d, Foxglove's layout import, plotjuggler -l
        ('share/' + package_name + '/config/rviz', glob('config/rviz/*.rviz')),
        ('share/' + package_name + '/config/foxglove', glob('config/foxglove/*.json')),
        ('share/' + package_name + '/config/plotjuggler', glob('config/plotjuggler/*.xml')),
    ],
    ext_modules=[_claw],
    install_requires=['setuptools', 'numpy', 'pyyaml'],
    extras_require={'bag': ['mcap', 'rosbags'], 'plot': ['matplotlib']},
    zip_safe=False,
    maintainer='vtol_tracking maintainers',
    maintainer_email='maintainers@vtol-tracking.invalid',
    description='Velocity-free trajectory tracking for VTOL UAVs (Abdessameud & Tayebi 2010).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'vtol-tracking = vtol_tracking.cli:main',
            'trajectory_generator = vtol_tracking.nodes.trajectory_generator:main',
            'controller = vtol_tracking.nodes.controller:main',
            'simulator = vtol_tracking.nodes.simulator:main',
            'recorder = vtol_tracking.nodes.recorder:main',
            'px4_bridge = vtol_tracking.nodes.px4_bridge:main',
            'mavros_bridge = vtol_tracking.nodes.mavros_bridge:main',
        ],
    },
)

from setuptools import find_packages, setup

package_name = 'fuzzypi_control'
CONFIG = '../../../config/'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        # The project's config/ (one source of truth) installed into this package's share, so an
        # installed node finds its files through the ament index (fuzzypi_common.paths).
        (
            'share/' + package_name + '/config',
            [
                CONFIG + name
                for name in (
                    'robot.yaml',
                    'ik.yaml',
                    'fuzzy_pi.yaml',
                    'fuzzy_rules.yaml',
                    'trajectory.yaml',
                    'estimator.yaml',
                )
            ],
        ),
        ('share/' + package_name + '/urdf', ['../../../urdf/thor_rd.urdf']),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='fuzzypi maintainers',
    maintainer_email='maintainers@fuzzypi.dev',
    description=(
        'PoE inverse kinematics and adaptive Fuzzy-PI end-effector control (the controller side).'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'ik_node = fuzzypi_control.ik_node:main',
            'fuzzy_pi_node = fuzzypi_control.fuzzy_pi_node:main',
            'estimator_node = fuzzypi_control.estimator_node:main',
            'arm_controllers = fuzzypi_control.arm_controllers:main',
        ],
    },
)

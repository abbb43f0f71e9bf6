from setuptools import find_packages, setup

package_name = 'fuzzypi_sim'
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
                    'sim.yaml',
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
        'PyBullet simulator and mock driver of a THOR-RD-like humanoid (the robot driver side).'
    ),
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'sim_node = fuzzypi_sim.sim_node:main',
            'mock_driver = fuzzypi_sim.mock_driver:main',
        ],
    },
)

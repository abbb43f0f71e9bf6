from setuptools import find_packages, setup

package_name = 'fuzzypi_bag'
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
        ('share/' + package_name + '/config', [CONFIG + name for name in ('bag.yaml',)]),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='fuzzypi maintainers',
    maintainer_email='maintainers@fuzzypi.dev',
    description='Record ROS 2 topics to rosbag2 MCAP bags and replay them, without rosbag2.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'bag_record = fuzzypi_bag.record:main',
            'bag_play = fuzzypi_bag.play:main',
            'bag_info = fuzzypi_bag.info:main',
            'bag_recover = fuzzypi_bag.recover:main',
        ],
    },
)

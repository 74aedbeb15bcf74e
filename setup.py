"""ament_python package definition, laid out as ros2/examples (branch jazzy)."""
from glob import glob

from setuptools import find_packages, setup

package_name = 'fingertip_grasp_ros'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/urdf', glob('urdf/*.urdf')),
        ('share/' + package_name + '/msg_docs', glob('msg_docs/*.md')),
        ('share/' + package_name + '/config', glob('config/*.yaml') + glob('config/*.xml')),
    ],
    install_requires=['setuptools'],
    # optional: the Ray backend of `dataset`/`evaluate`, and the MuJoCo judge
    # (requirements-cluster.txt pins both)
    extras_require={'cluster': ['ray==2.61.0'], 'mujoco': ['mujoco==4.2.0']},
    zip_safe=True,
    maintainer='fingertip_grasp_ros maintainers',
    maintainer_email='maintainers@fingertip-grasp-ros.invalid',
    description='Hierarchical Fingertip Space precision grasp planning for the Barrett hand.',
    license='Apache-2.0',
    python_requires='>=3.10',
    entry_points={
        'console_scripts': [
            'planner_node = fingertip_grasp_ros.ros.planner_node:main',
            'fingertip-grasp = fingertip_grasp_ros.tools.cli:main',
        ],
    },
)
